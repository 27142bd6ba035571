"""Picture of TCO: aggregated object shapes of a few tracks before and after TCO (and by the
GT boxes), one PNG.

Example::

    python tools/analysis_tools/plot_tco_shapes.py --seq-root data/synthetic/bench/val --sequence \
        synth_01001 \
        --before W/post_empty/val --after W/post_tco_gt/val --out W/tco_shapes_val.png

Each frame's points inside its box (grown 1 m in height, as TCO crops) are expressed in that
box's coordinates and stacked over the track: crisp where the boxes follow the object, smeared
where they do not. The tracks drawn are the ``--tracks`` longest vehicle tracks present in
both TrackSets that match a GT object (their GT boxes give the third column).
"""
import argparse
import os
import sys

import numpy as np


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seq-root', required=True)
    parser.add_argument('--sequence', required=True)
    parser.add_argument('--before', required=True, help='TrackSet dir before TCO')
    parser.add_argument('--after', required=True, help='TrackSet dir after TCO')
    parser.add_argument('--out', required=True, help='PNG path')
    parser.add_argument('--tracks', type=int, default=3)
    parser.add_argument('--label', type=int, default=0, help='class index (0: Car)')
    return parser.parse_args(argv)


def gt_track(seq, gt_id: str, frames) -> 'object':
    """The GT boxes (world) of object ``gt_id`` in ``frames`` as a Track (frames it misses
    are skipped)."""
    from ctrl_plugin.geometry import ego_to_world_boxes
    from ctrl_plugin.structures import Track
    rows, boxes = [], []
    for f in frames:
        gt = seq.frames[int(f)].gt
        hit = np.flatnonzero(gt.track_ids == gt_id) if gt is not None else []
        if len(hit):
            rows.append(int(f))
            boxes.append(ego_to_world_boxes(gt.bboxes_3d[hit[:1]], seq.frames[int(f)].ego2world)[0])
    return Track(f'gt:{gt_id}', 0, rows, np.array(boxes).reshape(-1, 7), np.ones(len(rows)))


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    from ctrl_plugin.postprocess import gt_base_boxes
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.structures import TrackSet
    from ctrl_plugin.visualization.shapes import plot_track_shapes, track_shape_panels
    seq = read_sequence(os.path.join(args.seq_root, args.sequence))
    before = TrackSet.load(os.path.join(args.before, f'{args.sequence}.npz'))
    after = {t.track_id: t for t in TrackSet.load(os.path.join(args.after,
                                                                f'{args.sequence}.npz'))}
    cands = sorted((t for t in before if t.label == args.label and t.track_id in after),
                   key=len, reverse=True)
    matched = gt_base_boxes(TrackSet(before.sequence_name, cands, before.num_frames), seq)
    chosen = [t for t in cands if t.track_id in matched][:args.tracks]
    if not chosen:
        raise SystemExit(f'{args.sequence}: no track of label {args.label} in both TrackSets '
                         'that matches a GT object')
    rows = track_shape_panels(seq, [[(f'track {t.track_id}: before TCO', t),
                                     ('after TCO', after[t.track_id]),
                                     ('GT boxes', gt_track(seq, matched[t.track_id].gt_track_id,
                                                           t.frame_idx))] for t in chosen])
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    plot_track_shapes(args.out, rows, title=f'{args.sequence}: stacked shapes in box coordinates')
    print(f'wrote {args.out} ({len(rows)} tracks)')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
