# Runs inside Blender (Debian's blender 3.4): imports one dance file of `bailando export` (.bvh,
# .glb) or of tools/blender/glb_to_fbx.py (.fbx) with the importer's default options, and writes
# JSON with the world position of every bone head of the imported armature at the requested dance
# frames, for tests/motion/interop/blender_test.py to compare with the exporter's forward
# kinematics.
#
#   blender -b --factory-startup --python tests/motion/interop/blender_check.py -- \
#       --in dance.glb --out bones.json --frames 0,183,367
#
# Frames are the dance's (0-based, 60 fps); the Blender frame that shows each depends on the
# importer and is written beside it: BVH frame f is Blender frame f + 1 (the importer's Start
# Frame 1), glTF time t is Blender frame t * 60 (the scene is set to 60 fps before the import, as
# the glTF importer keys at the scene's rate), FBX time t is Blender frame t * 60 + 1 (the FBX
# importer's Animation Offset 1; it takes the file's frame rate).
#
# Axes: the importers' defaults are kept (what a user gets from File > Import): the BVH importer
# converts forward -Z / up Y to Blender's forward -Y / up Z, the glTF importer +Y up to +Z up, and
# the FBX importer reads the file's axes (tools/blender/glb_to_fbx.py writes Y up, -Z forward).
# All three map our (x, y, z) to Blender's (x, -z, y); "positions" undoes that, so they are in
# the exporter's frame (metres, +y up, the figure facing +z); "blender_positions" are the raw
# Blender world coordinates. Each sample also has every bone's world rotation from its rest pose
# ("rotations", 3x3, our frame) and, for files with a mesh, the skinned mesh's vertices as Blender
# deforms them ("mesh_vertices", our frame, in the mesh's vertex order).
import builtins
import json
import math
import os
import sys
import traceback

import bpy
from mathutils import Matrix, Vector

# Debian 12's BVH importer opens files with mode 'rU', which its Python 3.11 rejects ('U' was
# removed); universal newlines are the default for text mode anyway.
_open = builtins.open


def _open_without_u(file, mode='r', *args, **kwargs):
    if isinstance(mode, str) and 'U' in mode:
        mode = mode.replace('U', '') or 'r'
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

# Debian 12's glTF importer (io_scene_gltf2 3.4.50) uses np.bool, which its numpy 1.24 removed:
# with the default Shading ("Use Normal Data") every mesh import fails with "module 'numpy' has no
# attribute 'bool'". Restore the alias (it was the builtin bool).
import numpy

if 'bool' not in numpy.__dict__:
    numpy.bool = bool

SMPL_JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
]
FPS = 60


def parse_args():
    argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
    args = {'frames': None}
    i = 0
    while i < len(argv):
        key = argv[i]
        if key in ('--in', '--out', '--frames') and i + 1 < len(argv):
            args[key[2:]] = argv[i + 1]
            i += 2
        else:
            raise SystemExit('blender_check: unexpected argument %r' % key)
    if 'in' not in args or 'out' not in args:
        raise SystemExit('usage: blender -b --factory-startup --python blender_check.py -- '
                         '--in FILE.{bvh,glb,fbx} --out BONES.json [--frames 0,10,20]')
    return args


def import_file(path):
    """Imports `path` into an empty 60 fps scene; returns (format, Blender frame of dance frame 0)."""
    ext = os.path.splitext(path)[1].lower()
    scene = bpy.context.scene
    scene.render.fps = FPS
    scene.render.fps_base = 1.0
    if ext == '.bvh':
        # Defaults (Armature target, scale 1, Start Frame 1, native Euler order: ZXY here,
        # forward -Z / up Y) with Update Scene FPS and Update Scene Duration on, as
        # docs/motion-interop.md tells users (the scene is at 60 fps already).
        result = bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True,
                                         update_scene_duration=True)
        offset = 1
    elif ext in ('.glb', '.gltf'):
        result = bpy.ops.import_scene.gltf(filepath=path)  # defaults: +Y up -> +Z up
        offset = 0
    elif ext == '.fbx':
        result = bpy.ops.import_scene.fbx(filepath=path)  # defaults: file's axes and units, offset 1
        offset = 1
    else:
        raise SystemExit('blender_check: %s: expected .bvh, .glb, .gltf or .fbx' % path)
    if 'FINISHED' not in result:
        raise SystemExit('blender_check: importing %s failed: %s' % (path, result))
    return ext[1:], offset


def describe_meshes(armature):
    meshes = []
    for ob in bpy.data.objects:
        if ob.type != 'MESH':
            continue
        modifiers = [m for m in ob.modifiers if m.type == 'ARMATURE']
        meshes.append({
            'name': ob.name,
            'vertices': len(ob.data.vertices),
            'vertex_groups': len(ob.vertex_groups),
            'armature_modifier_object': modifiers[0].object.name if modifiers and modifiers[0].object else None,
            'parent': ob.parent.name if ob.parent else None,
        })
    return meshes


def fbx_file_summary(path):
    """What the FBX file itself says (Blender's own FBX parser, no import): axes, units, frame
    rate, takes, the models and their local transforms as written, skin clusters."""
    from io_scene_fbx import parse_fbx

    root, version = parse_fbx.parse(path)

    def children(elem, name):
        return [c for c in elem.elems if c.id == name]

    def properties(elem):
        out = {}
        for p70 in children(elem, b'Properties70'):
            for p in p70.elems:
                values = p.props[4:]
                out[p.props[0].decode()] = [v.decode() if isinstance(v, bytes) else v for v in values]
        return out

    def name_of(elem):
        return elem.props[1].split(b'\x00')[0].decode()

    settings = properties(children(root, b'GlobalSettings')[0])
    objects = children(root, b'Objects')[0]
    models = []
    for m in children(objects, b'Model'):
        p = properties(m)
        models.append({'name': name_of(m), 'type': m.props[2].decode(),
                       'translation': p.get('Lcl Translation', [0, 0, 0]),
                       'rotation_degrees': p.get('Lcl Rotation', [0, 0, 0]),
                       'scaling': p.get('Lcl Scaling', [1, 1, 1])})
    deformers = [(name_of(d), d.props[2].decode()) for d in children(objects, b'Deformer')]
    stacks = []
    for s in children(objects, b'AnimationStack'):
        p = properties(s)
        stacks.append({'name': name_of(s), 'local_start': p.get('LocalStart', [0])[0],
                       'local_stop': p.get('LocalStop', [0])[0]})
    keys = ['UpAxis', 'UpAxisSign', 'FrontAxis', 'FrontAxisSign', 'CoordAxis', 'CoordAxisSign',
            'UnitScaleFactor', 'TimeMode', 'CustomFrameRate']
    return {
        'version': version,
        'global_settings': {k: settings[k][0] for k in keys if k in settings},
        'ktime_per_second': 46186158000,
        'models': models,
        'skins': sum(1 for _, kind in deformers if kind == 'Skin'),
        'clusters': sum(1 for _, kind in deformers if kind == 'Cluster'),
        'animation_stacks': stacks,
    }


def main():
    args = parse_args()
    path = os.path.abspath(args['in'])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    fmt, offset = import_file(path)
    scene = bpy.context.scene

    armatures = [ob for ob in bpy.data.objects if ob.type == 'ARMATURE']
    if len(armatures) != 1:
        raise SystemExit('blender_check: %s: expected one armature, found %d' % (path, len(armatures)))
    arm = armatures[0]
    bones = arm.pose.bones
    missing = [name for name in SMPL_JOINTS if name not in bones]
    if missing:
        raise SystemExit('blender_check: %s: bones missing: %s (have %s)'
                         % (path, ', '.join(missing), ', '.join(b.name for b in bones)))
    action = arm.animation_data.action if arm.animation_data else None
    if action is None:
        raise SystemExit('blender_check: %s: the armature has no active action' % path)
    first_key, last_key = action.frame_range
    num_frames = int(round(last_key - first_key)) + 1

    if args['frames']:
        frames = [int(f) for f in args['frames'].split(',')]
    else:
        frames = [0, (num_frames - 1) // 2, num_frames - 1]

    # Our frame from Blender's: (x, y, z) -> (x, z, -y), a rotation by -90 degrees about X.
    to_ours = Matrix.Rotation(-math.pi / 2, 3, 'X')
    to_blender = to_ours.transposed()
    meshes = [ob for ob in bpy.data.objects if ob.type == 'MESH']
    samples = []
    for f in frames:
        blender_frame = f + offset
        scene.frame_set(blender_frame)
        world = arm.matrix_world
        raw = [list(world @ bones[name].head) for name in SMPL_JOINTS]
        ours = [list(to_ours @ Vector(p)) for p in raw]
        # The rotation each bone has turned by from its rest pose, in world space: what skinning
        # applies to the points it carries. In our frame it is the joint's world rotation
        # R_world (kinematics.h), whatever frame the importer gave the bone itself.
        rotations = []
        for name in SMPL_JOINTS:
            pb = bones[name]
            delta = (world @ pb.matrix).to_3x3() @ (world @ pb.bone.matrix_local).to_3x3().inverted()
            delta = to_ours @ delta @ to_blender
            delta.normalize()
            rotations.append([list(row) for row in delta])
        sample = {'frame': f, 'blender_frame': blender_frame, 'positions': ours,
                  'blender_positions': raw, 'rotations': rotations}
        if meshes:
            # The skinned figure as the viewport shows it (modifiers applied), world coordinates.
            depsgraph = bpy.context.evaluated_depsgraph_get()
            ob = meshes[0].evaluated_get(depsgraph)
            mesh = ob.to_mesh()
            co = numpy.empty(len(mesh.vertices) * 3, dtype=numpy.float64)
            mesh.vertices.foreach_get('co', co)
            ob.to_mesh_clear()
            m = numpy.array(to_ours) @ numpy.array(ob.matrix_world)[:3]  # (3, 4)
            co = co.reshape(-1, 3) @ m[:, :3].T + m[:, 3]
            sample['mesh'] = meshes[0].name
            sample['mesh_vertices'] = numpy.round(co, 7).tolist()
        samples.append(sample)

    report = {
        'file': os.path.basename(path),
        'format': fmt,
        'blender_version': bpy.app.version_string,
        'scene_fps': scene.render.fps / scene.render.fps_base,
        'armature': arm.name,
        'bones': len(bones),
        'bone_names': [b.name for b in bones],
        'action': action.name,
        'action_frame_range': [first_key, last_key],
        'action_frames': num_frames,
        'axis_mapping': 'positions = (x, z, -y) of the Blender world coordinates',
        'meshes': describe_meshes(arm),
        'joints': SMPL_JOINTS,
        'samples': samples,
    }
    if fmt == 'fbx':
        report['fbx_file'] = fbx_file_summary(path)
    with _open(args['out'], 'w') as out:
        json.dump(report, out, indent=1)
        out.write('\n')
    print('blender_check: %s (%s): %d bones, action %r keys %g..%g, %d frames sampled -> %s'
          % (report['file'], fmt, len(bones), action.name, first_key, last_key, len(samples),
             args['out']))


try:
    main()
except SystemExit as e:
    print(e, file=sys.stderr)
    sys.stderr.flush()
    os._exit(1 if not isinstance(e.code, int) else e.code)
except Exception:
    traceback.print_exc()
    sys.stderr.flush()
    os._exit(1)
sys.stdout.flush()
os._exit(0)
