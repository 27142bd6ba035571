#!/usr/bin/env bash
# README command #1: set up the environment (idempotent) and run the main job on the embedded
# default. Today's stages, end to end:
#   1. real data: convert PandaSet seq 002 into the project's format, statistics, BEV pictures,
#      and a pass through the mmdet3d dataset pipeline;
#   2. the synthetic benchmark: generate (or reuse) the `bench` preset, simulate base
#      detections on its val split and score them (Waymo-style AP/APH, T-FN/H-FP/H-TP);
#   3. bidirectional immortal tracking of those detections, scored the same way (+ MOT);
#   4. the val split's track databases and their statistics;
#   5. the train split: simulated detections, tracks, track databases;
#   6. train the track-centric refiner (configs/synthetic/ctrl_refiner_synthetic.py; reused
#      when its final checkpoint exists, REFINER_RETRAIN=1 trains again);
#   7. refine the val split, score it, the temporal-smoothing baseline, one comparison table
#      and the refiner's quality and speed benchmarks.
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
  echo "[main] 1/7 converting $PANDASET -> $OUT"
  $PY tools/convert_sequences.py pandaset "$PANDASET" --out "$OUT"
  echo "[main] statistics and BEV pictures -> $WORK"
  $PY tools/inspect_sequences.py "$OUT" --bev-dir "$WORK" --frames 0 38 75 \
    --json "$WORK/statistics.json"
  echo "[main] mmdet3d dataset check (SequenceFrameDataset through the registry)"
  $PY tools/browse_dataset_summary.py configs/smoke/sequence_frames_smoke.py --data-root "$OUT"
else
  echo "[main] 1/7 skipped: no PandaSet sequence at $PANDASET (set PANDASET=...)"
fi
echo "[main] 2/7 synthetic benchmark -> $SYNTH/bench (cached after the first run)"
$PY tools/synth.py --preset bench --out "$SYNTH" --workers 2
echo "[main] simulated base detections on the val split -> $WORK/dets/val"
$PY tools/simulate_detections.py "$SYNTH/bench/val" --out "$WORK/dets/val"
$PY tools/evaluate.py --gt "$SYNTH/bench/val" --pred "$WORK/dets/val" \
  --json "$WORK/dets/val_eval.json" --title "simulated base detections, synthetic bench val"
echo "[main] 3/7 bidirectional immortal tracking -> $WORK/tracks/val"
$PY tools/track.py "$WORK/dets/val" --seq-root "$SYNTH/bench/val" --out "$WORK/tracks/val" \
  --overwrite
$PY tools/evaluate.py --gt "$SYNTH/bench/val" --pred "$WORK/tracks/val" \
  --json "$WORK/tracks/val_eval.json" --title "bidirectional tracks, synthetic bench val"
echo "[main] 4/7 track databases of the val split -> $WORK/trackdata/val"
$PY tools/create_track_data.py --seq-root "$SYNTH/bench/val" --tracks "$WORK/tracks/val" \
  --out "$WORK/trackdata/val" --split val --overwrite
$PY benchmarks/bench_trackdata.py --seq "$SYNTH/bench/val/synth_01001" \
  --tracks "$WORK/tracks/val/synth_01001.npz" --manifest "$WORK/trackdata/val/manifest.json" \
  --max-tracks 500 \
  || echo "[main] (track-database build-speed target missed; see the table above)"
echo "[main] 5/7 the train split: detections, tracks, track databases -> $WORK/*/train"
$PY tools/simulate_detections.py "$SYNTH/bench/train" --out "$WORK/dets/train"
$PY tools/track.py "$WORK/dets/train" --seq-root "$SYNTH/bench/train" --out "$WORK/tracks/train" \
  --workers 2
$PY tools/create_track_data.py --seq-root "$SYNTH/bench/train" --tracks "$WORK/tracks/train" \
  --out "$WORK/trackdata/train" --split train --workers 2
CONFIG=configs/synthetic/ctrl_refiner_synthetic.py
REFINER="$WORK/refiner"
PATHS=(train_dataloader.dataset.ann_file="$WORK/trackdata/train/manifest.json"
       val_dataloader.dataset.ann_file="$WORK/trackdata/val/manifest.json"
       test_dataloader.dataset.ann_file="$WORK/trackdata/val/manifest.json"
       val_evaluator.seq_root="$SYNTH/bench/val" test_evaluator.seq_root="$SYNTH/bench/val")
EPOCHS=$($PY -c "from mmengine.config import Config; print(Config.fromfile('$CONFIG').train_cfg.max_epochs)")
CKPT="$REFINER/epoch_$EPOCHS.pth"
if [ -f "$CKPT" ] && [ "${REFINER_RETRAIN:-0}" != 1 ]; then
  echo "[main] 6/7 refiner: reusing $CKPT (REFINER_RETRAIN=1 to train again)"
else
  echo "[main] 6/7 training the refiner ($CONFIG, $EPOCHS epochs) -> $REFINER"
  OMP_NUM_THREADS=2 $PY tools/train.py "$CONFIG" --work-dir "$REFINER" \
    --cfg-options "${PATHS[@]}" train_cfg.val_interval=$((EPOCHS + 1))
fi
echo "[main] 7/7 refining the val split -> $WORK/refined/val"
OMP_NUM_THREADS=2 $PY tools/test.py "$CONFIG" "$CKPT" --work-dir "$REFINER" \
  --cfg-options "${PATHS[@]}" test_evaluator.out_dir="$WORK/refined/val"
$PY tools/evaluate.py --gt "$SYNTH/bench/val" --pred "$WORK/refined/val" \
  --json "$WORK/refined/val_eval.json" --title "refined tracks, synthetic bench val"
$PY tools/smooth_tracks.py "$WORK/tracks/val" --out "$WORK/smoothed/val"
$PY tools/evaluate.py --gt "$SYNTH/bench/val" --pred "$WORK/smoothed/val" \
  --json "$WORK/smoothed/val_eval.json" --title "temporal smoothing of the tracks (baseline)"
$PY tools/compare_results.py --reference tracks \
  --title "synthetic bench val: every stage (AP/APH %, T-FN/H-FP/H-TP %, MOTA %)" \
  --stage "base detections=$WORK/dets/val_eval.json" \
  --stage "tracks=$WORK/tracks/val_eval.json" \
  --stage "smoothing=$WORK/smoothed/val_eval.json" \
  --stage "refined=$WORK/refined/val_eval.json"
$PY benchmarks/bench_refiner.py quality --tracks "$WORK/tracks/val_eval.json" \
  --refined "$WORK/refined/val_eval.json" --smoothing "$WORK/smoothed/val_eval.json" \
  || echo "[main] (refiner quality target missed; see the table above)"
$PY benchmarks/bench_refiner.py speed "$CONFIG" "$CKPT" \
  --manifest "$WORK/trackdata/val/manifest.json" --sequence synth_01001 --threads 2 \
  || echo "[main] (refiner speed target missed; see the table above)"
echo "[main] done"
