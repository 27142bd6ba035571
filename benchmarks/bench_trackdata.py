"""Track-database build speed and dataset statistics.

    python benchmarks/bench_trackdata.py --seq data/synthetic/bench/val/synth_01001 \
        --tracks work_dirs/main/tracks/val/synth_01001.npz \
        --manifest work_dirs/trackdata/train/manifest.json

**Speed**: building the database of one 200-frame sequence from its TrackSet, the build
excluding and the reading of the point files reported separately (target: build < 10 s on one
core for a ~150-track sequence; the time scales with the proposals and kept points, printed).
**Statistics** of a manifest's TrackDataset: tracks per class, frames (proposals) per track,
points per track, and the positive / negative proposal ratio after TrackCentricAssigner.
Exits 1 when the speed target is missed.
"""
import argparse
import sys
import time

import numpy as np
import torch

TARGET_S = 10.0


def speed(seq_dir: str, track_path: str, limit: int) -> bool:
    """Time the build of all tracks and of the ``limit`` longest; True when the target holds
    for the ``limit``-track case (the issue's "~150 tracks")."""
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.structures import TrackSet
    from ctrl_plugin.track_database import build_sequence_track_data
    seq = read_sequence(seq_dir)
    full = TrackSet.load(track_path)
    longest = sorted(full.tracks, key=len, reverse=True)[:limit]
    cases = [('all tracks', full), (f'{limit} longest', TrackSet(full.sequence_name, longest,
                                                                 full.num_frames))]
    print(f'{"case":<14}{"tracks":>7}{"proposals":>10}{"points":>10}{"build s":>9}'
          f'{"read s":>8}{"total s":>9}')
    ok = True
    for name, ts in cases:
        start = time.perf_counter()
        _, _, _, st = build_sequence_track_data(seq, ts)
        total = time.perf_counter() - start
        print(f'{name:<14}{st.tracks:>7}{st.proposals:>10}{st.points:>10}'
              f'{st.build_seconds:>9.2f}{st.read_seconds:>8.2f}{total:>9.2f}')
        ok = st.build_seconds < TARGET_S
    print(f'target: build of ~{limit} tracks < {TARGET_S:.0f} s -> {"yes" if ok else "NO"}')
    return ok


def statistics(manifest: str, max_tracks: int) -> None:
    """Per-class statistics of a manifest (first ``max_tracks`` tracks for the ratio)."""
    from mmdet3d.registry import DATASETS
    ds = DATASETS.build(dict(type='TrackDataset', ann_file=manifest,
                             pipeline=[dict(type='AssignTrackTargets')]))
    rows = {c: dict(tracks=0, frames=[], points=[], pos=0, neg=0) for c in range(3)}
    for i in range(min(len(ds), max_tracks)):
        item = ds[i]
        r = rows[item['label']]
        r['tracks'] += 1
        r['frames'].append(len(item['proposals']))
        r['points'].append(len(item['points']))
        pos = int((item['assigned_gt'] >= 0).sum())
        r['pos'] += pos
        r['neg'] += len(item['proposals']) - pos
    names = ('Car', 'Pedestrian', 'Cyclist')
    print(f'{"class":<11}{"tracks":>8}{"frames/trk":>12}{"points/trk":>12}{"pos %":>8}')
    for c, r in rows.items():
        if r['tracks']:
            print(f'{names[c]:<11}{r["tracks"]:>8}{np.mean(r["frames"]):>12.1f}'
                  f'{np.mean(r["points"]):>12.0f}'
                  f'{100 * r["pos"] / max(1, r["pos"] + r["neg"]):>8.1f}')


def main(argv=None) -> int:
    """Run; 0 when the speed target holds."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--seq', default='data/synthetic/bench/val/synth_01001')
    parser.add_argument('--tracks', default='work_dirs/main/tracks/val/synth_01001.npz')
    parser.add_argument('--manifest', default=None)
    parser.add_argument('--max-tracks', type=int, default=100000)
    parser.add_argument('--limit', type=int, default=150, help='tracks of the target case')
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    import ctrl_plugin  # noqa: F401
    ok = speed(args.seq, args.tracks, args.limit)
    if args.manifest:
        statistics(args.manifest, args.max_tracks)
    return 0 if ok else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
