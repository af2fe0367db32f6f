#!/usr/bin/python3
# The measured table of docs/motion.md ("Cleanup: measured"): the demo model's dances of held-out
# corpus clips and of real songs, generated with --cleanup none, rigid and foot-lock, compared by
# `bailando evaluate-motion`'s plausibility measures (foot skating with Lodge's floor and with
# --floor-window 2, penetration under Lodge's floor and under the files' floor) and Beat Align
# Score, and by how far the foot lock moved the joints outside contact (the root's lift aside);
# RIGID's forward-kinematics error (bailando export of its joints); BAS's noise floor (how far RIGID
# alone and 5 mm of smooth noise move each dance's BAS); how often the legs come within 6 cm of
# each other (shins and feet, centre lines: they pass through each other) and their bones jump
# (turn by more than 15 degrees in a frame), and the rotation pops of RIGID and FOOT_LOCK on the
# model's skeleton; how far the foot lock moves the motion beats; a sampled dance (temperature 1)
# exported
# with each cleanup and read back by Blender (tests/motion/interop/blender_check.py); the cost per
# frame (cleanup_bench).
# Run from the repository root with Debian's python3 (numpy) after building bailando and
# cleanup_bench:
#   /usr/bin/python3 tools/measure_cleanup.py --out out/cleanup SONG...
# Songs are any audio files (the table used five from Debian's wesnoth-1.16-music and
# singularity-music packages). Prints one Markdown row per dance and a summary.
import argparse
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np

CLEANUPS = ['none', 'rigid', 'foot-lock']


def run(cmd, log=None):
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit('failed (exit %d): %s\n%s' % (result.returncode, ' '.join(cmd),
                                                result.stderr[-3000:]))
    return result.stderr


# The Beat Align Score's noise floor: the raw dance with smooth random noise added to every joint
# coordinate (white noise through a Gaussian of NOISE_SIGMA_FRAMES, scaled to NOISE_MM standard
# deviation; seeded by the dance's name), a change nobody would see. How far BAS moves under it
# says how far a 60 s dance's BAS moves by chance.
NOISE_MM = 5.0
NOISE_SIGMA_FRAMES = 10


def smooth_noise(shape, seed):
    rng = np.random.default_rng(seed)
    radius = 4 * NOISE_SIGMA_FRAMES
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / NOISE_SIGMA_FRAMES) ** 2)
    white = rng.normal(size=(shape[0] + 2 * radius,) + tuple(shape[1:]))
    smooth = np.apply_along_axis(lambda x: np.convolve(x, kernel, mode='valid'), 0, white)
    return smooth * (NOISE_MM / 1000 / smooth.std())


# The legs' shins (knee -> ankle) and feet (ankle -> toe): SMPL joints, left and right.
LEFT_LEG_SEGMENTS = ((4, 7), (7, 10))
RIGHT_LEG_SEGMENTS = ((5, 8), (8, 11))


def segment_distance(a0, a1, b0, b1):
    """Per frame, the shortest distance between segments a0-a1 and b0-b1 ((T, 3) each): the
    closest points' parameters clamped to the segments, as core/motion/motion_cleanup.cc."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    denom = np.maximum(a * e - b * b, 1e-12)
    s = np.clip((b * f - c * e) / denom, 0, 1)
    t = (b * s + f) / np.maximum(e, 1e-12)
    s = np.where(t < 0, np.clip(-c / np.maximum(a, 1e-12), 0, 1),
                 np.where(t > 1, np.clip((b - c) / np.maximum(a, 1e-12), 0, 1), s))
    t = np.clip(t, 0, 1)
    return np.linalg.norm(a0 + d1 * s[:, None] - (b0 + d2 * t[:, None]), axis=-1)


# A bone of the legs (thigh, shin, foot) that turns by more than this between consecutive frames
# jumps (the inverse kinematics' kJumpDegrees: only there may a local rotation pop).
JUMP_DEGREES = 15.0
LEG_BONES = ((1, 4), (4, 7), (7, 10), (2, 5), (5, 8), (8, 11))


def leg_bone_jumps(joints):
    """How many times a leg bone turns by more than JUMP_DEGREES from one frame to the next."""
    jumps = 0
    for parent, child in LEG_BONES:
        bone = joints[:, child] - joints[:, parent]
        bone /= np.linalg.norm(bone, axis=-1, keepdims=True)
        cos = np.clip((bone[1:] * bone[:-1]).sum(-1), -1, 1)
        jumps += int((np.degrees(np.arccos(cos)) > JUMP_DEGREES).sum())
    return jumps


# Motion beats as the Beat Align Score finds them (docs/metrics.md): strict local minima of the
# mean joint speed, smoothed by scipy's gaussian_filter1d (sigma 5 frames, reflect mode, radius
# 20). A generated beat with no foot-locked one within BEAT_MATCH_FRAMES is lost.
BEAT_SIGMA_FRAMES = 5
BEAT_MATCH_FRAMES = 5


def motion_beats(joints):
    speed = np.linalg.norm(np.diff(joints, axis=0), axis=-1).mean(axis=1)
    radius = 4 * BEAT_SIGMA_FRAMES
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / BEAT_SIGMA_FRAMES) ** 2)
    smooth = np.convolve(np.pad(speed, radius, mode='symmetric'), kernel / kernel.sum(), 'valid')
    inner = np.arange(1, len(smooth) - 1)
    return inner[(smooth[inner] < smooth[inner - 1]) & (smooth[inner] < smooth[inner + 1])]


def beat_shifts(raw_joints, locked_joints):
    """For each motion beat of the raw dance, the frames to the foot-locked dance's nearest one
    (positive: later), and how many have none within BEAT_MATCH_FRAMES."""
    raw, locked = motion_beats(raw_joints), motion_beats(locked_joints)
    if len(raw) == 0 or len(locked) == 0:
        return [], len(raw)
    nearest = locked[np.abs(locked[None, :] - raw[:, None]).argmin(axis=1)] - raw
    return [int(d) for d in nearest if abs(d) <= BEAT_MATCH_FRAMES], int(
        (np.abs(nearest) > BEAT_MATCH_FRAMES).sum())


def leg_gap(joints):
    """Per frame, how close the two legs' shins and feet come (metres, centre lines)."""
    return np.min([segment_distance(joints[:, p], joints[:, q], joints[:, u], joints[:, v])
                   for p, q in LEFT_LEG_SEGMENTS for u, v in RIGHT_LEG_SEGMENTS], axis=0)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--out', required=True)
    parser.add_argument('--bailando', default='build/bin/bailando')
    parser.add_argument('--bench', default='build/bin/cleanup_bench')
    parser.add_argument('--model', default='models/demo')
    parser.add_argument('--corpus-clips', type=int, default=3)
    parser.add_argument('--corpus-seed', type=int, default=22)
    parser.add_argument('--blender', default=shutil.which('blender'))
    # Another generation mode for the table's dances, e.g. --generate-args='--shift 15' or
    # --generate-args='--temperature 1 --seed 2' (default: greedy, the sliding window).
    parser.add_argument('--generate-args', default='')
    # Generate through a running bailando-server instead (serving --model), so that streamed
    # modes are measured: --server localhost:50051 --generate-args=--low-latency.
    parser.add_argument('--server', default='')
    parser.add_argument('--client', default='build/bin/bailando-client')
    parser.add_argument('--skip-extras', action='store_true',
                        help='only the per-dance table (no Blender read-back, no cost bench)')
    parser.add_argument('songs', nargs='*')
    args = parser.parse_args()
    out = args.out
    os.makedirs(os.path.join(out, 'music'), exist_ok=True)
    os.makedirs(os.path.join(out, 'features'), exist_ok=True)
    b = args.bailando

    # Music: held-out corpus clips (features and audio from synth-corpus) and the songs.
    corpus = os.path.join(out, 'corpus')
    if not os.path.isdir(corpus):
        run([b, 'synth-corpus', '--clips', '0', '--heldout', str(args.corpus_clips), '--seed',
             str(args.corpus_seed), '--out', corpus])
    clips = []  # (name, features, audio)
    for name in sorted(os.listdir(corpus)):
        d = os.path.join(corpus, name)
        if os.path.isdir(d):
            # synth-corpus writes music.wav, or music.flac with --audio-format flac16.
            audio = [f for f in sorted(os.listdir(d)) if f.startswith('music.')]
            clips.append((name, os.path.join(d, 'features.npy'), os.path.join(d, audio[0])))
    for song in args.songs:
        name = re.sub(r'[^A-Za-z0-9]+', '_', os.path.splitext(os.path.basename(song))[0]).strip('_')
        features = os.path.join(out, 'features', name + '.npy')
        if not os.path.exists(features):
            run([b, 'features', song, '--out', features])
        clips.append((name, features, song))

    # Dances: greedy with each cleanup, and their foot contacts.
    for cleanup in CLEANUPS:
        os.makedirs(os.path.join(out, cleanup), exist_ok=True)
    for name, features, audio in clips:
        # The music for the Beat Align Score, as 60 fps features (extracted once, not per run).
        music60 = os.path.join(out, 'music', name + '.npy')
        if not os.path.exists(music60):
            run([b, 'features', '--fps', '60', audio, '--out', music60])
        for cleanup in CLEANUPS:
            if os.path.exists(os.path.join(out, cleanup + '-contacts', name + '.npy')):
                continue
            outputs = ['--out', os.path.join(out, cleanup, name + '.npy'), '--cleanup', cleanup,
                       '--foot-contacts-out', os.path.join(out, cleanup, name + '.contacts')]
            if args.server:  # the stream's own cleanup, chunk by chunk (e.g. --low-latency)
                run([args.client, '--server', args.server, '--features', features, '--quiet'] +
                    outputs + args.generate_args.split())
            else:
                run([b, 'generate', '--model', args.model, '--features', features] + outputs +
                    args.generate_args.split())
    # evaluate-motion wants every .npy of the folder to be a dance: the contacts sidecars were
    # written without the extension; rename them into a sibling folder.
    for cleanup in CLEANUPS:
        cdir = os.path.join(out, cleanup + '-contacts')
        os.makedirs(cdir, exist_ok=True)
        for name, _, _ in clips:
            src = os.path.join(out, cleanup, name + '.contacts')
            if os.path.exists(src):
                os.replace(src, os.path.join(cdir, name + '.npy'))

    os.makedirs(os.path.join(out, 'noise'), exist_ok=True)
    for name, _, _ in clips:
        noisy = os.path.join(out, 'noise', name + '.npy')
        if not os.path.exists(noisy):
            raw_j = np.load(os.path.join(out, 'none', name + '.npy'))
            seed = int.from_bytes(name.encode(), 'little') % (2 ** 32)
            np.save(noisy, (raw_j + smooth_noise(raw_j.shape, seed)).astype(np.float32))

    floor = None
    metrics = {}
    # RIGID's and the noisy dances' figure here is their BAS (RIGID's own is its FK error, below).
    # 'model': the rotation turns on the model's skeleton, as a stream's rotations are read.
    for cleanup, floors in (('none', ('lodge', 'window', 'rest')),
                            ('foot-lock', ('lodge', 'window', 'rest', 'model')),
                            ('rigid', ('lodge', 'model')), ('noise', ('lodge',))):
        for floor_name in floors:
            extra = {'lodge': [], 'window': ['--floor-window', '2'], 'rest': None,
                     'model': ['--model', args.model]}[floor_name]
            if extra is None:
                # The files' floor: minus the rest pose's pelvis height (export --fk-out lifts by
                # it; frame 0's pelvis of a RIGID dance is at the root position).
                if floor is None:
                    first = os.path.join(out, 'rigid', clips[0][0] + '.npy')
                    fk = os.path.join(out, 'fk.npy')
                    run([b, 'export', '--model', args.model, '--joints', first, '--out',
                         os.path.join(out, 'first.bvh'), '--fk-out', fk])
                    floor = -(float(np.load(fk)[0, 0, 1]) - float(np.load(first)[0, 0, 1]))
                extra = ['--floor-height', '%.6f' % floor]
            path = os.path.join(out, 'metrics-%s-%s.json' % (cleanup, floor_name))
            if not os.path.exists(path):
                    run([b, 'evaluate-motion', '--generated', os.path.join(out, cleanup),
                     '--reference', os.path.join(out, cleanup), '--music',
                     os.path.join(out, 'music'), '--out', path] + extra)
            with open(path) as f:
                metrics[(cleanup, floor_name)] = {c['name']: c for c in json.load(f)['clips']}

    def clip_metric(cleanup, floor_name, name, key):
        return metrics[(cleanup, floor_name)][name].get(key)

    print('floor (the files\', rest pose): y = %.4f m' % floor)
    print('| dance | frames | skating raw / foot-lock (Lodge\'s floor) | skating raw / foot-lock '
          '(--floor-window 2) | penetration raw / foot-lock (mm, rest floor) | foot-lock under Lodge\'s '
          'floor (mm) | root raised (max mm) | pose change outside contact (mean mm, frames) | '
          'swinging leg change (mean mm, leg-frames) | BAS raw / foot-lock | BAS rigid / raw + '
          '%g mm noise | legs within 6 cm raw / foot-lock (%% of frames) | leg bones jumping, rigid / '
          'foot-lock | rotation pops, rigid / foot-lock | RIGID FK error (max mm) |' % NOISE_MM)
    print('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    totals = {'lodge_raw': [], 'lodge_lock': [], 'moving_raw': [], 'moving_lock': [],
              'change': [], 'bas': [], 'leg': [], 'bas_raw': [], 'bas_lock': [],
              'bas_rigid_change': [], 'bas_noise_change': [], 'frames': [], 'close_raw': [],
              'close_lock': [], 'jumps_rigid': [], 'jumps_lock': [], 'pops_rigid': [],
              'pops_lock': [], 'beat_shifts': [], 'beats_lost': []}
    fmt = lambda v, p='%.3f': ('-' if v is None else p % v)
    for name, _, _ in clips:
        raw_j = np.load(os.path.join(out, 'none', name + '.npy')).astype(np.float64)
        rigid_j = np.load(os.path.join(out, 'rigid', name + '.npy')).astype(np.float64)
        lock_j = np.load(os.path.join(out, 'foot-lock', name + '.npy')).astype(np.float64)
        contacts = np.load(os.path.join(out, 'foot-lock-contacts', name + '.npy')).astype(bool)
        mg_raw = clip_metric('none', 'window', name, 'foot_skating_ratio')
        mg_lock = clip_metric('foot-lock', 'window', name, 'foot_skating_ratio')
        lift = lock_j[:, 0, 1] - rigid_j[:, 0, 1]
        free = ~contacts.any(axis=1)
        pose_change = np.linalg.norm(lock_j - (raw_j + lift[:, None, None] * np.array([0, 1, 0])),
                                     axis=-1)
        change = pose_change[free].mean() * 1000 if free.any() else None
        lodge_raw = clip_metric('none', 'lodge', name, 'foot_skating_ratio')
        lodge_lock = clip_metric('foot-lock', 'lodge', name, 'foot_skating_ratio')
        pen_raw = clip_metric('none', 'rest', name, 'ground_penetration_mm')
        pen_lock = clip_metric('foot-lock', 'rest', name, 'ground_penetration_mm')
        pen_lock_lodge = clip_metric('foot-lock', 'lodge', name, 'ground_penetration_mm')
        bas_raw = clip_metric('none', 'lodge', name, 'bas')
        bas_lock = clip_metric('foot-lock', 'lodge', name, 'bas')
        bas_rigid = clip_metric('rigid', 'lodge', name, 'bas')
        bas_noise = clip_metric('noise', 'lodge', name, 'bas')
        # RIGID's rotations against its joints, as `bailando export --cleanup rigid` reports them.
        fk_log = run([b, 'export', '--model', args.model, '--joints',
                      os.path.join(out, 'none', name + '.npy'), '--cleanup', 'rigid', '--out',
                      os.path.join(out, 'rigid', name + '.bvh')])
        fk_max = float(re.search(r'\(cleanup rigid\): .*max ([0-9.]+) mm', fk_log).group(1))
        # Each leg in the frames where it has no contact (swinging): how far the lock moved its
        # knee, ankle and toe (the root's lift aside): what a pin's blend-out leaves.
        leg_sum, leg_frames = 0.0, 0
        for leg_joints, cols in (((4, 7, 10), (0, 2)), ((5, 8, 11), (1, 3))):
            swing = ~contacts[:, list(cols)].any(axis=1)
            leg_sum += pose_change[swing][:, list(leg_joints)].mean(axis=1).sum()
            leg_frames += int(swing.sum())
        leg_change = 1000 * leg_sum / leg_frames if leg_frames else None
        if leg_change is not None:
            totals['leg'].append(leg_change)
        for key, value in (('lodge_raw', lodge_raw), ('lodge_lock', lodge_lock),
                           ('moving_raw', mg_raw), ('moving_lock', mg_lock), ('change', change)):
            if value is not None:
                totals[key].append(value)
        if None not in (bas_raw, bas_lock, bas_rigid, bas_noise):
            totals['bas'].append(abs(bas_lock - bas_raw))
            totals['bas_raw'].append(bas_raw)
            totals['bas_lock'].append(bas_lock)
            totals['bas_rigid_change'].append(abs(bas_rigid - bas_raw))
            totals['bas_noise_change'].append(abs(bas_noise - bas_raw))
        close_raw = int((leg_gap(raw_j) < 0.06).sum())
        close_lock = int((leg_gap(lock_j) < 0.06).sum())
        totals['frames'].append(raw_j.shape[0])
        totals['close_raw'].append(close_raw)
        totals['close_lock'].append(close_lock)
        jumps_rigid, jumps_lock = leg_bone_jumps(rigid_j), leg_bone_jumps(lock_j)
        totals['jumps_rigid'].append(jumps_rigid)
        totals['jumps_lock'].append(jumps_lock)
        pops_rigid = clip_metric('rigid', 'model', name, 'rotation_pops') or 0
        pops_lock = clip_metric('foot-lock', 'model', name, 'rotation_pops') or 0
        totals['pops_rigid'].append(pops_rigid)
        totals['pops_lock'].append(pops_lock)
        shifts, lost = beat_shifts(raw_j, lock_j)
        totals['beat_shifts'] += shifts
        totals['beats_lost'].append(lost)
        print('| %s | %d | %s / %s | %s / %s | %s / %s | %s | %.0f | %s (%d) | %s (%d) | %s / %s '
              '| %s / %s | %.2f / %.2f | %d / %d | %d / %d | %.4f |' % (
            name, raw_j.shape[0], fmt(lodge_raw), fmt(lodge_lock), fmt(mg_raw), fmt(mg_lock),
            fmt(pen_raw, '%.1f'), fmt(pen_lock, '%.1f'), fmt(pen_lock_lodge, '%.1f'),
            lift.max() * 1000, fmt(change, '%.1f'), free.sum(), fmt(leg_change, '%.1f'),
            leg_frames, fmt(bas_raw, '%.4f'),
            fmt(bas_lock, '%.4f'), fmt(bas_rigid, '%.4f'), fmt(bas_noise, '%.4f'),
            100 * close_raw / raw_j.shape[0], 100 * close_lock / raw_j.shape[0], jumps_rigid,
            jumps_lock, pops_rigid, pops_lock, fk_max))
    mean = lambda k: float(np.mean(totals[k])) if totals[k] else float('nan')
    print('means: skating (Lodge) raw %.3f, foot-lock %.3f (%.0f %% of raw); skating (tracking '
          'floor) raw %.3f, foot-lock %.3f (%.0f %% of raw); pose change outside contact %.1f mm; '
          'swinging leg change %.1f mm; |BAS change| max %.4f' % (
              mean('lodge_raw'), mean('lodge_lock'), 100 * mean('lodge_lock') / mean('lodge_raw'),
              mean('moving_raw'), mean('moving_lock'),
              100 * mean('moving_lock') / mean('moving_raw'), mean('change'), mean('leg'),
              max(totals['bas']) if totals['bas'] else float('nan')))
    if totals['frames']:
        print('legs within 6 cm of each other: raw %.2f %%, foot-lock %.2f %% of the frames' % (
            100 * sum(totals['close_raw']) / sum(totals['frames']),
            100 * sum(totals['close_lock']) / sum(totals['frames'])))
        print('leg bones turning more than %g degrees in a frame: rigid %d, foot-lock %d times in '
              '%d frames' % (JUMP_DEGREES, sum(totals['jumps_rigid']), sum(totals['jumps_lock']),
                             sum(totals['frames'])))
        print('frames with a local rotation turning more than 30 degrees (the model\'s skeleton): '
              'rigid %d, foot-lock %d' % (sum(totals['pops_rigid']), sum(totals['pops_lock'])))
        shifts = np.array(totals['beat_shifts'])
        beats = len(shifts) + sum(totals['beats_lost'])
        if beats:
            print('motion beats, foot-lock against raw: %d beats, %+.3f frames later on average, '
                  '%.0f %% of those matched moved, %d none within %d frames' % (
                      beats, shifts.mean() if len(shifts) else float('nan'),
                      100 * (shifts != 0).mean() if len(shifts) else float('nan'),
                      sum(totals['beats_lost']), BEAT_MATCH_FRAMES))
    # BAS as the paper reports it (the mean over the dances), and each dance's change against what
    # RIGID alone and the noise move it by.
    if totals['bas']:
        print('BAS over the dances: raw %.4f, foot-lock %.4f (change %+.4f); per dance |change| '
              'foot-lock mean %.4f max %.4f, rigid mean %.4f max %.4f, %g mm noise mean %.4f max '
              '%.4f' % (mean('bas_raw'), mean('bas_lock'), mean('bas_lock') - mean('bas_raw'),
                        mean('bas'), max(totals['bas']), mean('bas_rigid_change'),
                        max(totals['bas_rigid_change']), NOISE_MM, mean('bas_noise_change'),
                        max(totals['bas_noise_change'])))

    # A sampled dance (temperature 1) exported as GLB and read back by Blender, against the joints
    # generate wrote with the same cleanup (lifted to the files' floor).
    if args.blender and clips and not args.skip_extras:
        name, features, _ = clips[-1]
        frames = None
        raw_path = os.path.join(out, 'sampled-none.npy')
        for cleanup in ('none', 'rigid'):
            # The joints generate sends with this cleanup, and the file export makes of the raw
            # joints with the same cleanup (as a client exporting what it streamed would).
            joints_path = os.path.join(out, 'sampled-%s.npy' % cleanup)
            run([b, 'generate', '--model', args.model, '--features', features, '--out',
                 joints_path, '--cleanup', cleanup, '--temperature', '1', '--seed', '1'])
            glb = os.path.join(out, 'sampled-%s.glb' % cleanup)
            fk = os.path.join(out, 'sampled-%s.fk.npy' % cleanup)
            run([b, 'export', '--model', args.model, '--joints', raw_path, '--cleanup', cleanup,
                 '--out', glb, '--fk-out', fk])
            joints = np.load(joints_path).astype(np.float64)
            lift = float(np.load(fk)[0, 0, 1]) - joints[0, 0, 1]
            if frames is None:
                frames = list(range(0, joints.shape[0], 10))
            bones = os.path.join(out, 'sampled-%s.bones.json' % cleanup)
            run([args.blender, '-b', '--factory-startup', '--python',
                 os.path.abspath('tests/motion/interop/blender_check.py'), '--', '--in', glb,
                 '--out', bones, '--frames', ','.join(str(f) for f in frames)])
            with open(bones) as f:
                report = json.load(f)
            errors = []
            for sample in report['samples']:
                f = sample['frame']
                got = np.array(sample['positions'], dtype=np.float64)
                want = joints[f] + np.array([0, lift, 0])
                errors.extend(np.linalg.norm(got - want, axis=-1) * 1000)
            errors = np.array(errors)
            print('sampled dance (%s, temperature 1, seed 1), --cleanup %s, GLB read back by '
                  'Blender at %d frames: mean %.2f mm, p99 %.2f mm, max %.2f mm' % (
                      name, cleanup, len(frames), errors.mean(), np.percentile(errors, 99),
                      errors.max()))

    # The cost per frame, on the first song's (or clip's) raw dance.
    if os.access(args.bench, os.X_OK) and clips and not args.skip_extras:
        sys.stdout.flush()
        subprocess.run([args.bench, '--model', args.model, '--joints',
                        os.path.join(out, 'none', clips[-1][0] + '.npy')])


if __name__ == '__main__':
    main()
