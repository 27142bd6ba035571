#!/usr/bin/env bash
# README command #1: set up the environment (idempotent) and run the main job on the embedded
# default. For now (foundation stage) the largest real end-to-end job is: convert the real
# PandaSet sequence into the project's format, read it back through the mmdet3d dataset, print
# its statistics and draw BEV pictures. Later stages (tracking, refinement) extend this job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
PANDASET=${PANDASET:-../shared/data/pandaset_002}
OUT=${OUT:-data/sequences}
WORK=${WORK:-work_dirs/main}
PY=.venv/bin/python
echo "[main] converting $PANDASET -> $OUT"
$PY tools/convert_sequences.py pandaset "$PANDASET" --out "$OUT"
echo "[main] statistics and BEV pictures -> $WORK"
$PY tools/inspect_sequences.py "$OUT" --bev-dir "$WORK" --frames 0 38 75 --json "$WORK/statistics.json"
echo "[main] mmdet3d dataset check (SequenceFrameDataset through the registry)"
$PY tools/browse_dataset_summary.py configs/smoke/sequence_frames_smoke.py \
  --data-root "$OUT"
