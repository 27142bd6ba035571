"""Post-processing: Track TTA, empty-box removal and TCO against the refined tracks.

From the metric JSONs of ``tools/analysis_tools/evaluate.py --json`` and the stats JSONs of
``tools/stage_tools/postprocess.py --json`` (``benchmarks/run_all_stages.sh`` writes them)::

    python benchmarks/bench_postprocess.py --refined W/refined/val_eval.json \
        --tta W/refined_tta/val_eval.json --empty W/post_empty/val_eval.json \
        --tco-auto W/post_tco/val_eval.json --tco-gt W/post_tco_gt/val_eval.json \
        --tco-stats W/post_tco/val_stats.json --tta-time W/refined_tta/val_time.json

Prints, per class, the L1 3D AP at the normal and the strict IoU (vehicle 0.7 / 0.8, cyclist
0.5 / 0.6 — the paper's TCO table) and L2 APH of every stage, each stage's change, TTA's cost
(× the plain refiner's time) and TCO's time per 100 track frames (one core per sequence).

Targets: TCO with one GT box per track ≥ +10 strict L1 AP for Car and Cyclist (paper +11.6 /
+10.0); automatic TCO no loss (≥ −0.1) of strict L1 AP for Car and Cyclist; TCO < 1 s per 100
track frames. TTA (paper +0.3 vehicle APH) and empty removal are reported, not targeted.
Exits 1 when a target is missed.
"""
import argparse
import json
import math
import sys

RIGID = ('Car', 'Cyclist')
CLASSES = ('Car', 'Pedestrian', 'Cyclist')
TCO_GT_GAIN = 10.0
TCO_AUTO_TOLERANCE = -0.1
TCO_SECONDS_PER_100 = 1.0
COLUMNS = (('L1 AP', 'L1_3D_AP'), ('L1 strict', 'L1_3D_AP_strict'), ('L2 APH', 'L2_3D_APH'))


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--refined', required=True, help='metrics JSON of the refined tracks')
    parser.add_argument('--tta', help='metrics JSON of the TTA-refined tracks')
    parser.add_argument('--empty', help='metrics JSON after empty-box removal')
    parser.add_argument('--tco-auto', help='metrics JSON after TCO, automatic base frames')
    parser.add_argument('--tco-gt', help='metrics JSON after TCO with one GT box per track')
    parser.add_argument('--tco-stats',
                        help='tools/stage_tools/postprocess.py --json of the TCO step')
    parser.add_argument('--tta-time', help='JSON {"refine_s": .., "tta_s": ..}')
    return parser.parse_args(argv)


def load(path: str) -> dict:
    """A JSON file, or SystemExit naming it."""
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError) as err:
        raise SystemExit(f'{path}: {err}') from None


def value(metrics: dict, cls: str, key: str) -> float:
    """A metric in %, NaN where the class has no GT."""
    v = metrics.get(f'{cls}/{key}')
    return float('nan') if v is None else 100.0 * float(v)


def table(stages) -> str:
    """Rows: stage × class; columns: the metrics and their change from the previous stage."""
    head = f'{"stage":<22}{"class":<12}' + ''.join(f'{c:>11}{"Δ":>8}' for c, _ in COLUMNS)
    lines = [head, '-' * len(head)]
    prev = None
    for name, m in stages:
        for cls in CLASSES:
            row = f'{name:<22}{cls:<12}'
            for _, key in COLUMNS:
                v = value(m, cls, key)
                d = v - value(prev, cls, key) if prev is not None else float('nan')
                row += f'{v:>11.2f}' + (f'{d:>+8.2f}' if not math.isnan(d) else f'{"":>8}')
            lines.append(row)
        prev = m
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Entry point: table, costs, targets."""
    args = parse_args(argv)
    stages = [('refined', load(args.refined))]
    for name, path in (('+ TTA', args.tta), ('+ empty removal', args.empty),
                       ('+ TCO (auto)', args.tco_auto)):
        if path:
            stages.append((name, load(path)))
    print(table(stages))
    ok = True
    prev = stages[-2][1] if args.tco_auto and len(stages) > 1 else None
    if args.tco_gt:
        before = prev if prev is not None else stages[-1][1]
        gt = load(args.tco_gt)
        print('\n' + table([('before TCO', before), ('+ TCO (one GT box)', gt)]))
        for cls in RIGID:
            gain = value(gt, cls, 'L1_3D_AP_strict') - value(before, cls, 'L1_3D_AP_strict')
            if math.isnan(gain):
                print(f'target: {cls} TCO (one GT box): no GT, not scored')
                continue
            hit = gain >= TCO_GT_GAIN
            ok &= hit
            print(f'target: {cls} strict L1 AP, TCO with one GT box ≥ +{TCO_GT_GAIN:.0f} -> '
                  f'{gain:+.2f} ({"yes" if hit else "NO"})')
    if args.tco_auto and prev is not None:
        auto = stages[-1][1]
        for cls in RIGID:
            gain = value(auto, cls, 'L1_3D_AP_strict') - value(prev, cls, 'L1_3D_AP_strict')
            if math.isnan(gain):
                continue
            hit = gain >= TCO_AUTO_TOLERANCE
            ok &= hit
            print(f'target: {cls} strict L1 AP, automatic TCO no loss -> {gain:+.2f} '
                  f'({"yes" if hit else "NO"})')
    if args.tco_stats:
        st = next((s for s in load(args.tco_stats)['steps']
                   if s['type'] == 'TrackCoherenceOptimizer'), None)
        if st is None or not st.get('track_frames'):
            raise SystemExit(f'{args.tco_stats}: no TrackCoherenceOptimizer step with frames')
        per100 = 100.0 * st['seconds'] / st['track_frames']
        hit = per100 < TCO_SECONDS_PER_100
        ok &= hit
        print(f'TCO: {int(st["tracks"])} tracks, {int(st["track_frames"])} frames, '
              f'{st["seconds"]:.1f} s of one core per sequence summed')
        print(f'target: TCO < {TCO_SECONDS_PER_100:.0f} s per 100 track frames -> {per100:.2f} s '
              f'({"yes" if hit else "NO"})')
    if args.tta_time:
        t = load(args.tta_time)
        print(f'TTA cost: {t["tta_s"]:.0f} s vs {t["refine_s"]:.0f} s without '
              f'(× {t["tta_s"] / max(t["refine_s"], 1e-9):.1f}; the pipeline\'s fixed start-up '
              'is in both)')
    return 0 if ok else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
