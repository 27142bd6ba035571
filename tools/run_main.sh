#!/usr/bin/env bash
# README command #1: set up the environment (idempotent) and run the main job on the embedded
# default. Today's stages, end to end:
#   1. real data: convert PandaSet seq 002 into the project's format, statistics, BEV pictures,
#      and a pass through the mmdet3d dataset pipeline;
#   2. the synthetic benchmark: generate (or reuse) the `bench` preset, simulate base
#      detections on its val split and score them (Waymo-style AP/APH, T-FN/H-FP/H-TP);
#   3. bidirectional immortal tracking of those detections, scored the same way (+ MOT);
#   4. the val split's track databases and their statistics.
# The refinement stage extends this job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
PANDASET=${PANDASET:-../shared/data/pandaset_002}
OUT=${OUT:-data/sequences}
SYNTH=${SYNTH:-data/synthetic}
WORK=${WORK:-work_dirs/main}
PY=.venv/bin/python
if [ -f "$PANDASET/poses.npz" ]; then
  echo "[main] 1/4 converting $PANDASET -> $OUT"
  $PY tools/convert_sequences.py pandaset "$PANDASET" --out "$OUT"
  echo "[main] statistics and BEV pictures -> $WORK"
  $PY tools/inspect_sequences.py "$OUT" --bev-dir "$WORK" --frames 0 38 75 \
    --json "$WORK/statistics.json"
  echo "[main] mmdet3d dataset check (SequenceFrameDataset through the registry)"
  $PY tools/browse_dataset_summary.py configs/smoke/sequence_frames_smoke.py --data-root "$OUT"
else
  echo "[main] 1/4 skipped: no PandaSet sequence at $PANDASET (set PANDASET=...)"
fi
echo "[main] 2/4 synthetic benchmark -> $SYNTH/bench (cached after the first run)"
$PY tools/synth.py --preset bench --out "$SYNTH" --workers 2
echo "[main] simulated base detections on the val split -> $WORK/dets/val"
$PY tools/simulate_detections.py "$SYNTH/bench/val" --out "$WORK/dets/val"
$PY tools/evaluate.py --gt "$SYNTH/bench/val" --pred "$WORK/dets/val" \
  --json "$WORK/dets/val_eval.json" --title "simulated base detections, synthetic bench val"
echo "[main] 3/4 bidirectional immortal tracking -> $WORK/tracks/val"
$PY tools/track.py "$WORK/dets/val" --seq-root "$SYNTH/bench/val" --out "$WORK/tracks/val" \
  --overwrite
$PY tools/evaluate.py --gt "$SYNTH/bench/val" --pred "$WORK/tracks/val" \
  --json "$WORK/tracks/val_eval.json" --title "bidirectional tracks, synthetic bench val"
echo "[main] 4/4 track databases of the val split -> $WORK/trackdata/val"
$PY tools/create_track_data.py --seq-root "$SYNTH/bench/val" --tracks "$WORK/tracks/val" \
  --out "$WORK/trackdata/val" --split val --overwrite
$PY benchmarks/bench_trackdata.py --seq "$SYNTH/bench/val/synth_01001" \
  --tracks "$WORK/tracks/val/synth_01001.npz" --manifest "$WORK/trackdata/val/manifest.json" \
  --max-tracks 500 \
  || echo "[main] (track-database build-speed target missed; see the table above)"
