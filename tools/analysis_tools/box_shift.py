"""How far one stage moved another stage's boxes: per class, the rms of the change of the
boxes of the same track and frame, in the earlier box's frame.

    python tools/analysis_tools/box_shift.py work_dirs/main/simulated/val/proposals \
        work_dirs/main/simulated/val/refined

Both arguments are directories of ``<sequence>.npz`` TrackSets (world-frame boxes); tracks
are paired by id, boxes by frame. Columns: ``long`` / ``lat`` (m, along / across the earlier
box's heading), ``z`` (m, centre height), ``rel_l`` / ``rel_w`` / ``rel_h`` (later / earlier −
1) and ``yaw`` (rad, wrapped and folded as in
:func:`ctrl_plugin.evaluation.functional.detector_errors.box_errors`), over all paired boxes.
"""
import argparse
import os
import sys

import numpy as np

from ctrl_plugin.evaluation.functional.detector_errors import COMPONENTS, box_errors
from ctrl_plugin.structures import TrackSet

CLASSES = ('Car', 'Pedestrian', 'Cyclist')


def paired_changes(before: TrackSet, after: TrackSet) -> dict:
    """label → ``(M, 7)`` changes (COMPONENTS order) of the boxes both TrackSets hold."""
    earlier = {t.track_id: t for t in before}
    out = {}
    for t in after:
        b = earlier.get(t.track_id)
        if b is None:
            continue
        common, ia, ib = np.intersect1d(t.frame_idx, b.frame_idx, return_indices=True)
        if not len(common):
            continue
        err, _, _ = box_errors(np.asarray(t.boxes_world)[ia], np.asarray(b.boxes_world)[ib])
        out.setdefault(int(t.label), []).append(err)
    return {k: np.concatenate(v) for k, v in out.items()}


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('before', help='directory of the earlier stage\'s TrackSets')
    parser.add_argument('after', help='directory of the later stage\'s TrackSets')
    args = parser.parse_args(argv)
    for folder in (args.before, args.after):
        if not os.path.isdir(folder):
            print(f'error: {folder}: no such directory', file=sys.stderr)
            return 2
    names = sorted(f for f in os.listdir(args.after) if f.endswith('.npz'))
    missing = [n for n in names if not os.path.isfile(os.path.join(args.before, n))]
    if not names or missing:
        print(f'error: {args.after}: no TrackSets' if not names else
              f'error: {args.before}: missing {", ".join(missing)}', file=sys.stderr)
        return 2
    changes = {}
    for n in names:
        for label, ch in paired_changes(TrackSet.load(os.path.join(args.before, n)),
                                        TrackSet.load(os.path.join(args.after, n))).items():
            changes.setdefault(label, []).append(ch)
    print(f'{"class":<12}' + ''.join(f'{c:>8}' for c in COMPONENTS) + f'{"boxes":>9}')
    for label, name in enumerate(CLASSES):
        if label not in changes:
            continue
        ch = np.concatenate(changes[label])
        print(f'{name:<12}' + ''.join(f'{v:>8.3f}' for v in np.sqrt((ch ** 2).mean(0)))
              + f'{len(ch):>9d}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
