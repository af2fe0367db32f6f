# Converts a dance .glb of `bailando export` into an FBX for Unity and Mixamo, inside Blender
# (Debian's blender 3.4): the armature (24 SMPL bones), the skinned figure mesh and the dance
# baked as one take keyed at every frame, 60 fps.
#
#   blender -b --factory-startup --python tools/blender/glb_to_fbx.py -- in.glb out.fbx
#
# Settings (docs/motion-interop.md):
#   - import: the scene at 60 fps first (the glTF importer keys at the scene's frame rate), the
#     data kept in glTF's Y-up frame under an armature object turned to Blender's Z up (below);
#   - axes: Forward -Z, Up Y (the exporter's defaults): the file says Y up, front +Z,
#     right-handed (Maya's convention, what Unity expects); the figure faces +z as in the glTF.
#     "Apply Transform" off (experimental, and it leaves the armature's -90 degree turn anyway);
#   - scale: "FBX Units Scale": the file is in metres (UnitScaleFactor 100, i.e. 1 unit = 100 cm),
#     so Unity imports with "Convert Units" at scale 1 (no 100x root) and Blender reads it back at
#     1:1; the values are not rescaled (global scale 1);
#   - no leaf bones (Unity and Mixamo would show 5 extra "_end" bones), bone axes Y / X (Blender's),
#     only the armature and the mesh (no cameras or lights), deform bones all kept;
#   - animation: the active action baked over the scene's range 0 .. T-1 at every frame, every
#     bone keyed, no curve simplification (the default simplify factor 1 drops keys: up to 0.9 mm
#     off at ten sampled frames of the demo dance); one take named after the scene, "dance".
import os
import sys
import traceback

import bpy
from mathutils import Matrix

# Debian 12's glTF importer uses np.bool, which its numpy 1.24 removed (every mesh import fails
# with the default shading otherwise): restore the alias.
import numpy

if 'bool' not in numpy.__dict__:
    numpy.bool = bool

FPS = 60


def fail(message):
    print('glb_to_fbx: ' + message, file=sys.stderr)
    sys.stderr.flush()
    os._exit(1)


def main():
    argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
    if len(argv) != 2:
        fail('usage: blender -b --factory-startup --python tools/blender/glb_to_fbx.py -- IN.glb OUT.fbx')
    src, dst = (os.path.abspath(p) for p in argv)
    if not os.path.isfile(src):
        fail('%s: no such file' % src)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.name = 'dance'  # the FBX take's name
    scene.render.fps = FPS
    scene.render.fps_base = 1.0
    scene.unit_settings.system = 'METRIC'
    scene.unit_settings.scale_length = 1.0

    # Import in glTF's own Y-up frame: the importer's debug value 100 turns off its Y-up -> Z-up
    # conversion of the data and its bone heuristics, so every bone keeps its glTF node's rest
    # frame (identity: the FBX bones' rest frames and local rotations are then exactly the
    # dance's) and the mesh keeps the file's normals. The armature object is then turned by +90
    # degrees about X so that the figure stands in Blender's Z-up world; the FBX exporter's Y-up
    # conversion cancels that turn, so the FBX root transforms are identity (with the data in Z
    # up, Unity would show -90 degrees about X on the armature and the mesh). Turning the data
    # itself instead (Mesh.transform) spoils the custom normals next to the figure's zero-area
    # triangles.
    debug_value = bpy.app.debug_value
    bpy.app.debug_value = 100
    try:
        result = bpy.ops.import_scene.gltf(filepath=src)
    finally:
        bpy.app.debug_value = debug_value
    if 'FINISHED' not in result:
        fail('%s: glTF import failed' % src)
    armatures = [ob for ob in scene.objects if ob.type == 'ARMATURE']
    if len(armatures) != 1:
        fail('%s: expected one armature, found %d' % (src, len(armatures)))
    arm = armatures[0]
    action = arm.animation_data.action if arm.animation_data else None
    if action is None:
        fail('%s: the armature has no animation' % src)
    for ob in scene.objects:
        if ob is not arm and ob.parent is not arm:
            fail('%s: %s is not a child of the armature' % (src, ob.name))
        if ob is not arm and ob.matrix_world != Matrix.Identity(4):
            fail('%s: %s has a transform of its own' % (src, ob.name))
    # glTF (x, y, z) -> Blender (x, -z, y), exactly.
    arm.matrix_world = Matrix(((1, 0, 0, 0), (0, 0, -1, 0), (0, 1, 0, 0), (0, 0, 0, 1)))

    first, last = action.frame_range
    scene.frame_start = int(round(first))  # 0: glTF time 0
    scene.frame_end = int(round(last))
    # The FBX models' own transforms (what Unity shows when nothing plays, what Mixamo takes as
    # the pose) are those of the current frame: key the rest T-pose one frame before the dance
    # (outside the baked range) and export from there.
    rest_frame = scene.frame_start - 1
    for pb in arm.pose.bones:
        pb.location = (0, 0, 0)
        pb.rotation_quaternion = (1, 0, 0, 0)
        pb.scale = (1, 1, 1)
        for path in ('location', 'rotation_quaternion', 'scale'):
            pb.keyframe_insert(path, frame=rest_frame)
    scene.frame_set(rest_frame)

    os.makedirs(os.path.dirname(dst) or '.', exist_ok=True)
    result = bpy.ops.export_scene.fbx(
        filepath=dst,
        object_types={'ARMATURE', 'MESH'},
        axis_forward='-Z',
        axis_up='Y',
        use_space_transform=True,
        bake_space_transform=False,
        global_scale=1.0,
        apply_unit_scale=True,
        apply_scale_options='FBX_SCALE_UNITS',
        add_leaf_bones=False,
        primary_bone_axis='Y',
        secondary_bone_axis='X',
        use_armature_deform_only=False,
        armature_nodetype='NULL',
        use_mesh_modifiers=True,  # the exporter puts the armature in its rest pose for the mesh
        mesh_smooth_type='FACE',
        colors_type='SRGB',
        bake_anim=True,
        bake_anim_use_all_bones=True,
        bake_anim_use_nla_strips=False,
        bake_anim_use_all_actions=False,
        bake_anim_force_startend_keying=True,
        bake_anim_step=1.0,
        bake_anim_simplify_factor=0.0,
        path_mode='AUTO',
        embed_textures=False,
    )
    if 'FINISHED' not in result:
        fail('%s: FBX export failed: %s' % (dst, result))
    print('glb_to_fbx: %s -> %s (%d bones, dance frames %d..%d at %d fps)'
          % (os.path.basename(src), dst, len(arm.pose.bones), scene.frame_start, scene.frame_end,
             FPS))


try:
    main()
except Exception:
    traceback.print_exc()
    sys.stderr.flush()
    os._exit(1)
sys.stdout.flush()
os._exit(0)
