#!/usr/bin/python3
# The dance files of `bailando export` as Blender reads them (Debian's blender 3.4, headless): a
# dance of the demo model is exported to .bvh, .glb and --fk-out joints, the .glb is converted to
# .fbx by tools/blender/glb_to_fbx.py, and each file is imported into Blender by
# tests/motion/interop/blender_check.py at the first, a middle and the last frame. Checked:
#   - every bone head (world position) within 1 mm of the exporter's forward kinematics (--fk-out),
#     the importers' axis conversion undone ((x, y, z) -> Blender (x, -z, y));
#   - every bone's world rotation from its rest pose within 0.01 degrees of the GLB's own
#     rotations (this also covers the leaves' twist, which no joint position shows);
#   - .glb and .fbx: the skinned figure's vertices as Blender deforms them within 1 mm of glTF
#     skinning computed here from the GLB's own mesh, skin and animation;
#   - the GLB's rotations, through forward kinematics here, give the --fk-out joints, and its
#     triangles face along their normals (counter-clockwise front faces, as glTF has them);
#   - the FBX file: Y up (FrontAxis +Z), metres (UnitScaleFactor 100), 60 fps, one take
#     "dance" over the whole dance, identity root transforms, 24 bones and no leaf bones, one skin.
# Missing blender is a failure naming the package. Run from the repository root with Debian's
# python3 (numpy):
#   /usr/bin/python3 tests/motion/interop/blender_test.py --bailando build/bin/bailando
import argparse
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

POSITION_TOLERANCE_MM = 1.0
ROTATION_TOLERANCE_DEG = 0.01
FPS = 60
SMPL_JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
]
SMPL_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]

failures = []


def fail(message):
    print('blender_test: FAIL: ' + message, flush=True)
    failures.append(message)


def fatal(message):
    print('blender_test: FAIL: ' + message, flush=True)
    sys.exit(1)


# The scripts Blender runs, as absolute paths: Blender resolves a relative --python path against
# $PWD, which need not be the working directory (ctest changes the directory, not $PWD).
BLENDER_CHECK = os.path.abspath('tests/motion/interop/blender_check.py')
GLB_TO_FBX = os.path.abspath('tools/blender/glb_to_fbx.py')


def run(cmd, what, log):
    start = time.monotonic()
    with open(log, 'w') as out:
        result = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT)
    seconds = time.monotonic() - start
    if result.returncode != 0:
        with open(log) as f:
            sys.stdout.write(f.read()[-4000:])
        fatal('%s failed (exit %d): %s' % (what, result.returncode, ' '.join(cmd)))
    print('blender_test: %s: %.1f s' % (what, seconds), flush=True)
    return seconds


# ---- glTF reference: the GLB's own data, evaluated with numpy ----

COMPONENTS = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT4': 16}
DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
          5126: np.float32}


def read_glb(path):
    data = open(path, 'rb').read()
    magic, version, length = struct.unpack_from('<4sII', data, 0)
    if magic != b'glTF' or version != 2 or length != len(data):
        fatal('%s: not a glTF 2.0 binary' % path)
    offset, gltf, binary = 12, None, None
    while offset < length:
        chunk_length, chunk_type = struct.unpack_from('<II', data, offset)
        chunk = data[offset + 8:offset + 8 + chunk_length]
        if chunk_type == 0x4E4F534A:
            gltf = json.loads(chunk)
        elif chunk_type == 0x004E4942:
            binary = chunk
        offset += 8 + chunk_length
    return gltf, binary


def accessor(gltf, binary, index):
    a = gltf['accessors'][index]
    view = gltf['bufferViews'][a['bufferView']]
    dtype = np.dtype(DTYPES[a['componentType']])
    n = COMPONENTS[a['type']]
    stride = view.get('byteStride', 0)
    if stride not in (0, n * dtype.itemsize):
        fatal('interleaved accessors are not handled by this test')
    start = view.get('byteOffset', 0) + a.get('byteOffset', 0)
    values = np.frombuffer(binary, dtype=dtype, count=a['count'] * n, offset=start)
    return values.reshape(a['count'], n).astype(np.float64)


def quat_to_matrix(q):  # (..., 4) x, y, z, w -> (..., 3, 3)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def glb_reference(path):
    """World rotations (T, 24, 3, 3), joint positions (T, 24, 3) and a function giving the
    skinned vertices (V, 3) at a frame, all from the GLB's nodes, skin, mesh and animation."""
    gltf, binary = read_glb(path)
    nodes = gltf['nodes']
    names = [nodes[j].get('name') for j in range(24)]
    if names != SMPL_JOINTS:
        fatal('%s: nodes 0..23 are not the SMPL joints: %s' % (path, names))
    for j in range(24):
        children = nodes[j].get('children', [])
        if sorted(children) != [c for c in range(24) if SMPL_PARENTS[c] == j]:
            fatal('%s: node %s has children %s, not the SMPL ones' % (path, names[j], children))
    animation = gltf['animations'][0]
    times = None
    translation = None
    rotation = [None] * 24
    for channel in animation['channels']:
        sampler = animation['samplers'][channel['sampler']]
        node, target = channel['target']['node'], channel['target']['path']
        t = accessor(gltf, binary, sampler['input'])[:, 0]
        times = t if times is None else times
        if not np.array_equal(t, times):
            fatal('%s: samplers with different inputs' % path)
        values = accessor(gltf, binary, sampler['output'])
        if target == 'translation' and node == 0:
            translation = values
        elif target == 'rotation':
            rotation[node] = values
    num_frames = len(times)
    if not np.allclose(times, np.arange(num_frames) / FPS, atol=1e-6):
        fatal('%s: animation not keyed at every 1/%d s' % (path, FPS))
    rest_translation = [np.array(nodes[j].get('translation', [0, 0, 0]), dtype=np.float64)
                        for j in range(24)]
    local = np.stack([quat_to_matrix(rotation[j]) if rotation[j] is not None
                      else np.broadcast_to(np.eye(3), (num_frames, 3, 3)) for j in range(24)], 1)
    world_rot = np.zeros((num_frames, 24, 3, 3))
    world_pos = np.zeros((num_frames, 24, 3))
    for j in range(24):
        p = SMPL_PARENTS[j]
        if p < 0:
            world_rot[:, j] = local[:, j]
            world_pos[:, j] = translation if translation is not None else rest_translation[0]
        else:
            world_rot[:, j] = world_rot[:, p] @ local[:, j]
            world_pos[:, j] = world_pos[:, p] + world_rot[:, p] @ rest_translation[j]

    # Skinning: v' = sum_k w_k (Joint_world[j_k] @ InverseBind[j_k]) v.
    mesh_node = next(n for n in nodes if 'mesh' in n)
    skin = gltf['skins'][mesh_node['skin']]
    primitive = gltf['meshes'][mesh_node['mesh']]['primitives'][0]
    vertices = accessor(gltf, binary, primitive['attributes']['POSITION'])
    joints = accessor(gltf, binary, primitive['attributes']['JOINTS_0']).astype(np.int64)
    weights = accessor(gltf, binary, primitive['attributes']['WEIGHTS_0'])
    inverse_bind = accessor(gltf, binary, skin['inverseBindMatrices']).reshape(-1, 4, 4)
    inverse_bind = np.transpose(inverse_bind, (0, 2, 1))  # column-major -> row-major
    skin_joints = skin['joints']

    def skinned(frame):
        world = np.zeros((24, 4, 4))
        world[:, :3, :3] = world_rot[frame]
        world[:, :3, 3] = world_pos[frame]
        world[:, 3, 3] = 1
        joint_matrices = np.stack([world[skin_joints[i]] @ inverse_bind[i]
                                   for i in range(len(skin_joints))])
        v = np.concatenate([vertices, np.ones((len(vertices), 1))], 1)
        out = np.zeros((len(vertices), 3))
        for k in range(4):
            m = joint_matrices[joints[:, k]]  # (V, 4, 4)
            out += weights[:, k:k + 1] * np.einsum('vij,vj->vi', m, v)[:, :3]
        return out

    # Winding: glTF front faces are counter-clockwise, and with doubleSided false (the default)
    # viewers cull the back faces; a front face's normal must agree with its vertex normals.
    normals = accessor(gltf, binary, primitive['attributes']['NORMAL'])
    triangles = accessor(gltf, binary, primitive['indices']).astype(np.int64).reshape(-1, 3)
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    face_normals = np.cross(b - a, c - a)
    area = np.linalg.norm(face_normals, axis=1) / 2
    solid = area > 1e-10
    agree = np.einsum('ij,ij->i', face_normals, normals[triangles].sum(1)) > 0
    winding = {'triangles': len(triangles), 'zero_area': int((~solid).sum()),
               'counter_clockwise': int((agree & solid).sum()),
               'clockwise': int((~agree & solid).sum()),
               'double_sided': bool(gltf['materials'][primitive['material']].get('doubleSided',
                                                                                    False))}

    return {'frames': num_frames, 'rotations': world_rot, 'positions': world_pos,
            'skinned': skinned, 'vertex_count': len(vertices), 'winding': winding}


def rotation_angle_deg(a, b):  # (..., 3, 3) each
    # From the Frobenius distance, ||A - B|| = 2 sqrt(2) sin(angle / 2): accurate for small
    # angles, where arccos((trace - 1) / 2) of Blender's float32 matrices is noise of ~0.03 deg.
    d = np.linalg.norm(a - b, axis=(-2, -1))
    return np.degrees(2 * np.arcsin(np.clip(d / (2 * math.sqrt(2)), 0, 1)))


# ---- checks ----

def check_import(fmt, report, fk, reference):
    results = []
    if report['bones'] != 24 or sorted(report['bone_names']) != sorted(SMPL_JOINTS):
        fail('%s: the armature has bones %s, not the 24 SMPL joints' % (fmt, report['bone_names']))
    if report['action_frames'] != reference['frames']:
        fail('%s: the action has %d frames, the dance %d'
             % (fmt, report['action_frames'], reference['frames']))
    if abs(report['scene_fps'] - FPS) > 1e-3:
        fail('%s: the scene runs at %g fps, not %d' % (fmt, report['scene_fps'], FPS))
    if fmt in ('glb', 'fbx'):
        meshes = report['meshes']
        if len(meshes) != 1 or meshes[0]['armature_modifier_object'] != report['armature']:
            fail('%s: expected one mesh deformed by the armature, got %s' % (fmt, meshes))
    for sample in report['samples']:
        f = sample['frame']
        position_mm = np.linalg.norm(np.array(sample['positions']) - fk[f], axis=1) * 1000
        angle = rotation_angle_deg(np.array(sample['rotations']), reference['rotations'][f])
        line = {'format': fmt, 'frame': f, 'blender_frame': sample['blender_frame'],
                'bone_max_mm': float(position_mm.max()),
                'bone_worst': SMPL_JOINTS[int(position_mm.argmax())],
                'rotation_max_deg': float(angle.max()),
                'rotation_worst': SMPL_JOINTS[int(angle.argmax())]}
        text = ('blender_test: %s frame %d (Blender frame %d): bone heads max %.4f mm (%s), '
                'bone rotations max %.5f deg (%s)'
                % (fmt, f, sample['blender_frame'], line['bone_max_mm'], line['bone_worst'],
                   line['rotation_max_deg'], line['rotation_worst']))
        if 'mesh_vertices' in sample:
            got = np.array(sample['mesh_vertices'])
            want = reference['skinned'](f)
            if got.shape != want.shape:
                fail('%s frame %d: the mesh has %d vertices, the GLB %d'
                     % (fmt, f, len(got), len(want)))
            else:
                vertex_mm = np.linalg.norm(got - want, axis=1) * 1000
                line['mesh_max_mm'] = float(vertex_mm.max())
                text += ', skinned mesh max %.4f mm' % line['mesh_max_mm']
                if line['mesh_max_mm'] > POSITION_TOLERANCE_MM:
                    fail('%s frame %d: a skinned vertex is %.3f mm from glTF skinning (vertex %d)'
                         % (fmt, f, line['mesh_max_mm'], int(vertex_mm.argmax())))
        print(text, flush=True)
        if line['bone_max_mm'] > POSITION_TOLERANCE_MM:
            fail('%s frame %d: bone %s is %.3f mm from the forward kinematics (tolerance %g mm)'
                 % (fmt, f, line['bone_worst'], line['bone_max_mm'], POSITION_TOLERANCE_MM))
        if line['rotation_max_deg'] > ROTATION_TOLERANCE_DEG:
            fail('%s frame %d: bone %s is turned %.4f degrees from the GLB rotation (tolerance %g)'
                 % (fmt, f, line['rotation_worst'], line['rotation_max_deg'],
                    ROTATION_TOLERANCE_DEG))
        results.append(line)
    return results


def check_fbx_file(summary, num_frames):
    g = summary['global_settings']
    expected = {'UpAxis': 1, 'UpAxisSign': 1, 'FrontAxis': 2, 'FrontAxisSign': 1, 'CoordAxis': 0,
                'CoordAxisSign': 1, 'UnitScaleFactor': 100.0, 'CustomFrameRate': 60.0,
                'TimeMode': 3}
    for key, value in expected.items():
        if g.get(key) != value:
            fail('fbx file: GlobalSettings %s = %s, expected %s' % (key, g.get(key), value))
    limbs = [m for m in summary['models'] if m['type'] == 'LimbNode']
    names = sorted(m['name'] for m in limbs)
    if names != sorted(SMPL_JOINTS):
        fail('fbx file: bones %s, expected the 24 SMPL joints (no leaf bones)' % names)
    for m in summary['models']:
        if m['type'] in ('Null', 'Mesh'):
            if (max(abs(v) for v in m['rotation_degrees']) > 1e-3 or
                    max(abs(v) for v in m['translation']) > 1e-6 or
                    max(abs(v - 1) for v in m['scaling']) > 1e-6):
                fail('fbx file: root model %s (%s) has transform T %s R %s S %s, expected identity'
                     % (m['name'], m['type'], m['translation'], m['rotation_degrees'],
                        m['scaling']))
    rest = max((max(abs(v) for v in m['rotation_degrees']) for m in limbs), default=0)
    if rest > 1e-3:
        fail('fbx file: bone default rotations up to %.4f degrees, expected the T-pose (0)' % rest)
    if summary['skins'] != 1 or summary['clusters'] < 1:
        fail('fbx file: %d skins, %d clusters' % (summary['skins'], summary['clusters']))
    stacks = summary['animation_stacks']
    stop = (num_frames - 1) / FPS
    if (len(stacks) != 1 or stacks[0]['name'] != 'dance' or stacks[0]['local_start'] != 0 or
            abs(stacks[0]['local_stop'] / summary['ktime_per_second'] - stop) > 1e-6):
        fail('fbx file: takes %s, expected one take "dance" from 0 to %.4f s' % (stacks, stop))
    print('blender_test: fbx file: FBX %d, Y up, front +Z, UnitScaleFactor %g (metres), %g fps, '
          'take %r 0..%.3f s, %d bones, %d skin cluster(s)'
          % (summary['version'], g.get('UnitScaleFactor'), g.get('CustomFrameRate'),
             stacks[0]['name'] if stacks else None, stop, len(limbs), summary['clusters']),
          flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--bailando', required=True, help='the bailando binary')
    parser.add_argument('--blender', default=None, help='the blender executable (default: PATH)')
    parser.add_argument('--model', default='models/demo')
    parser.add_argument('--audio', default='tests/data/audio/synth120.flac')
    parser.add_argument('--json', default=None, help='write the measured errors here')
    args = parser.parse_args()

    for path in (BLENDER_CHECK, GLB_TO_FBX):
        if not os.path.isfile(path):
            fatal('%s not found: run from the repository root' % path)
    if not os.access(args.bailando, os.X_OK):
        fatal('%s is not an executable: build it (cmake --build build --target bailando)'
              % args.bailando)
    blender = args.blender or shutil.which('blender')
    if not blender or not os.access(blender, os.X_OK):
        fatal('blender not found: install the Debian package "blender" '
              '(scripts/install-deps.sh installs it)')

    build_dir = os.path.dirname(os.path.dirname(os.path.abspath(args.bailando)))
    tmp_root = os.path.join(build_dir, 'test-tmp')
    os.makedirs(tmp_root, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix='blender_test.', dir=tmp_root)
    keep = os.environ.get('BAILANDO_KEEP_TEST_FILES') == '1'
    try:
        return run_checks(args, blender, tmp)
    finally:
        if keep:
            print('blender_test: keeping %s' % tmp)
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def run_checks(args, blender, tmp):
    total = time.monotonic()
    t = lambda name: os.path.join(tmp, name)
    timings = {}
    run([args.bailando, 'features', args.audio, '--out', t('music.npy')], 'features', t('log'))
    run([args.bailando, 'generate', '--model', args.model, '--features', t('music.npy'),
         '--out', t('joints.npy')], 'generate', t('log'))
    timings['export'] = run([args.bailando, 'export', '--joints', t('joints.npy'), '--model',
                             args.model, '--out', t('dance.bvh'), '--out', t('dance.glb'),
                             '--fk-out', t('fk.npy')], 'export', t('log'))
    blender_cmd = [blender, '-b', '--factory-startup', '--python-exit-code', '1', '--python']
    timings['glb_to_fbx'] = run(blender_cmd + [GLB_TO_FBX, '--',
                                               t('dance.glb'), t('dance.fbx')],
                                'glb_to_fbx', t('log'))

    fk = np.load(t('fk.npy')).astype(np.float64)
    reference = glb_reference(t('dance.glb'))
    if fk.shape != (reference['frames'], 24, 3):
        fatal('fk.npy has shape %s, the GLB %d frames' % (fk.shape, reference['frames']))
    own_fk_mm = np.linalg.norm(reference['positions'] - fk, axis=2).max() * 1000
    print('blender_test: the GLB rotations through forward kinematics here vs --fk-out: max %.5f mm'
          % own_fk_mm, flush=True)
    if own_fk_mm > 0.01:
        fail('the GLB animation does not give the --fk-out joints (%.4f mm)' % own_fk_mm)

    w = reference['winding']
    print('blender_test: GLB mesh: %d triangles, %d of zero area; of the others %d face along '
          'their vertex normals (counter-clockwise seen from outside), %d away; doubleSided %s'
          % (w['triangles'], w['zero_area'], w['counter_clockwise'], w['clockwise'],
             w['double_sided']), flush=True)
    if w['clockwise'] > 0 and not w['double_sided']:
        fail('GLB mesh: %d of %d triangles are wound clockwise seen from outside (their normals '
             'point outwards): glTF front faces are counter-clockwise and doubleSided is false, so '
             'viewers that cull back faces show the figure inside out'
             % (w['clockwise'], w['triangles'] - w['zero_area']))

    n = reference['frames']
    frames = sorted({0, (n - 1) // 2, n - 1})
    # The comparison only sees a wrong frame mapping (an importer's start frame, the frame rate)
    # if the dance moves: a one-frame shift must move some joint well past the tolerance.
    shift_mm = min(np.linalg.norm(fk[min(f + 1, n - 1)] - fk[max(f - 1, 0)], axis=1).max() * 500
                   for f in frames)
    print('blender_test: sampled frames %s of %d; a one-frame shift moves a joint by >= %.1f mm'
          % (frames, n, shift_mm), flush=True)
    if n < 3 or shift_mm < 5 * POSITION_TOLERANCE_MM:
        fail('the dance hardly moves at the sampled frames (%.2f mm a frame): a frame shift '
             'would go unnoticed' % shift_mm)
    results = {'frames': n, 'sampled': frames, 'own_fk_max_mm': own_fk_mm, 'checks': []}
    for fmt in ('bvh', 'glb', 'fbx'):
        out = t('%s.json' % fmt)
        timings['blender_' + fmt] = run(
            blender_cmd + [BLENDER_CHECK, '--', '--in',
                           t('dance.' + fmt), '--out', out,
                           '--frames', ','.join(str(f) for f in frames)],
            'blender import ' + fmt, t('log'))
        with open(out) as f:
            report = json.load(f)
        results['checks'] += check_import(fmt, report, fk, reference)
        if fmt == 'fbx':
            check_fbx_file(report['fbx_file'], n)
    timings['total'] = time.monotonic() - total
    results['seconds'] = timings
    for fmt in ('bvh', 'glb', 'fbx'):
        lines = [c for c in results['checks'] if c['format'] == fmt]
        print('blender_test: %s: max over frames %s: bone heads %.4f mm, rotations %.5f deg%s'
              % (fmt, frames, max(c['bone_max_mm'] for c in lines),
                 max(c['rotation_max_deg'] for c in lines),
                 ', skinned mesh %.4f mm' % max(c['mesh_max_mm'] for c in lines)
                 if all('mesh_max_mm' in c for c in lines) else ''))
    print('blender_test: %.1f s in all' % timings['total'])
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(results, f, indent=1)
    if failures:
        print('blender_test: %d check(s) failed' % len(failures))
        return 1
    print('blender_test: PASS')
    return 0


if __name__ == '__main__':
    sys.exit(main())
