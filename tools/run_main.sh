#!/usr/bin/env bash
# README command #1: set up the environment (idempotent) and run the main job on the embedded
# default — the synthetic benchmark, then the real PandaSet sequence, through the one-command
# auto-labeller (tools/autolabel.py). Stages:
#   1. real data: convert PandaSet seq 002 into the project's format, statistics, BEV pictures,
#      and a pass through the mmdet3d dataset pipeline;
#   2. the synthetic benchmark: generate (or reuse) the `bench` preset (train / val / test);
#   3. bench val through tools/autolabel.py with --train-root bench/train: the models the
#      config names but that do not exist yet are trained first on the train split (the
#      rescorer; the refiner on the train tracks' cross-fitted rescored + smoothed proposals;
#      with DETECTOR=fsd or learned also the detector itself), then val is labelled
#      (detector → tracker → proposals → refiner + Track TTA → empty-box removal → TCO →
#      exports → report) and every stage is scored against its GT (the all-stages table,
#      with the points-free baselines);
#   4. bench test the same way (the models exist now: nothing is trained);
#   5. PandaSet 002 with the models trained on the synthetic bench (the domain gap).
# Val is for choosing; test is reported. Every step resumes (--resume): a second run redoes
# only what changed. DETECTOR=simulated (default: the simulated detector v3,
# configs/autolabel/autolabel_synthetic.py) or fsd (FSD trained on the bench first,
# configs/autolabel/autolabel_synthetic_fsd.py; about 1.3 h on 2 cores, see docs/usage.md "FSD") or
# learned (PointPillars of mmdet3d's model zoo, right-sized, trained on the bench first,
# configs/autolabel/autolabel_synthetic_learned.py).
# The stage-by-stage benchmark with its ablations and targets: benchmarks/run_all_stages.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
PANDASET=${PANDASET:-../shared/data/pandaset_002}
OUT=${OUT:-data/sequences}
SYNTH=${SYNTH:-data/synthetic}
BENCH=${BENCH:-bench}
DETECTOR=${DETECTOR:-simulated}
case "$DETECTOR" in
  simulated) CONFIG=${CONFIG:-configs/autolabel/autolabel_synthetic.py};;
  fsd) CONFIG=${CONFIG:-configs/autolabel/autolabel_synthetic_fsd.py};;
  learned) CONFIG=${CONFIG:-configs/autolabel/autolabel_synthetic_learned.py};;
  *) echo "DETECTOR must be simulated, learned or fsd"; exit 2;;
esac
WORK=${WORK:-work_dirs/main/$DETECTOR}
PY=.venv/bin/python
T0=$SECONDS
if [ -f "$PANDASET/poses.npz" ]; then
  echo "[main] 1/5 converting $PANDASET -> $OUT"
  $PY tools/dataset_converters/convert_sequences.py pandaset "$PANDASET" --out "$OUT"
  echo "[main] statistics and BEV pictures -> $WORK/pandaset_input"
  $PY tools/analysis_tools/inspect_sequences.py "$OUT" --bev-dir "$WORK/pandaset_input" --frames 0 38 75 \
    --json "$WORK/pandaset_input/statistics.json"
  echo "[main] mmdet3d dataset check (SequenceFrameDataset through the registry)"
  $PY tools/analysis_tools/browse_dataset_summary.py configs/smoke/sequence_frames_smoke.py --data-root "$OUT"
else
  echo "[main] 1/5 skipped: no PandaSet sequence at $PANDASET (set PANDASET=...)"
fi
echo "[main] 2/5 synthetic benchmark -> $SYNTH/$BENCH (cached after the first run)"
$PY tools/dataset_converters/synth.py --preset "$BENCH" --out "$SYNTH" --workers 2
for SPLIT in val test; do
  echo "[main] $([ $SPLIT = val ] && echo 3 || echo 4)/5 bench $SPLIT through $CONFIG" \
    "(models trained on bench train when missing) -> $WORK/$SPLIT"
  OMP_NUM_THREADS=2 $PY tools/autolabel.py "$CONFIG" --seq-root "$SYNTH/$BENCH/$SPLIT" \
    --out "$WORK/$SPLIT" --train-root "$SYNTH/$BENCH/train" --resume --workers 2
done
if [ -f "$PANDASET/poses.npz" ]; then
  echo "[main] 5/5 PandaSet 002 with the models trained on the synthetic bench -> $WORK/pandaset"
  OMP_NUM_THREADS=2 $PY tools/autolabel.py "$CONFIG" --seq-root "$OUT" --out "$WORK/pandaset" \
    --resume --workers 2
fi
echo "[main] done in $(((SECONDS - T0) / 60)) min $(((SECONDS - T0) % 60)) s (after set-up):" \
  "tables in $WORK/{val,test,pandaset}/quality.txt, reports $WORK/{val,test,pandaset}/report.html"
