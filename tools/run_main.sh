#!/usr/bin/env bash
# README command #1: set up the environment (idempotent) and run the main job on the embedded
# default. Stages, end to end:
#   1. real data: convert PandaSet seq 002 into the project's format, statistics, BEV pictures,
#      and a pass through the mmdet3d dataset pipeline;
#   2. the synthetic benchmark: generate (or reuse) the `bench` preset (train / val / test);
#   3. per split: simulated base detections (DETECTOR preset, default waymo_offline_v2),
#      bidirectional immortal tracking and track databases; val and test are scored;
#   4. train the track-centric refiner on the train split (configs/synthetic/
#      ctrl_refiner_synthetic.py; reused when its final checkpoint exists, REFINER_RETRAIN=1
#      trains again) and the points-free rescoring baseline on the train split's tracks;
#   5. per evaluation split (val, then test): refine, the baselines (temporal smoothing,
#      rescoring, smoothing + rescoring), one all-stages table, the refiner's quality targets;
#   6. the refiner's speed benchmark.
# Val is for choosing; test is reported. DETECTOR=waymo_offline reproduces the v1 detector;
# PROPOSALS=smoothed builds the track databases (the refiner's proposals) from the temporally
# smoothed tracks instead of the raw tracker output (PROPOSALS=tracks).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
PANDASET=${PANDASET:-../shared/data/pandaset_002}
OUT=${OUT:-data/sequences}
SYNTH=${SYNTH:-data/synthetic}
DETECTOR=${DETECTOR:-waymo_offline_v2}
PROPOSALS=${PROPOSALS:-tracks}
case "$PROPOSALS" in tracks|smoothed) ;; *) echo "PROPOSALS must be tracks or smoothed"; exit 2;; esac
WORK=${WORK:-work_dirs/main/${DETECTOR}_$PROPOSALS}
PY=.venv/bin/python
if [ -f "$PANDASET/poses.npz" ]; then
  echo "[main] 1/6 converting $PANDASET -> $OUT"
  $PY tools/convert_sequences.py pandaset "$PANDASET" --out "$OUT"
  echo "[main] statistics and BEV pictures -> $WORK"
  $PY tools/inspect_sequences.py "$OUT" --bev-dir "$WORK" --frames 0 38 75 \
    --json "$WORK/statistics.json"
  echo "[main] mmdet3d dataset check (SequenceFrameDataset through the registry)"
  $PY tools/browse_dataset_summary.py configs/smoke/sequence_frames_smoke.py --data-root "$OUT"
else
  echo "[main] 1/6 skipped: no PandaSet sequence at $PANDASET (set PANDASET=...)"
fi
echo "[main] 2/6 synthetic benchmark -> $SYNTH/bench (cached after the first run)"
$PY tools/synth.py --preset bench --out "$SYNTH" --workers 2
for SPLIT in train val test; do
  echo "[main] 3/6 $SPLIT split: $DETECTOR detections, tracks, track databases -> $WORK/*/$SPLIT"
  $PY tools/simulate_detections.py "$SYNTH/bench/$SPLIT" --out "$WORK/dets/$SPLIT" \
    --preset "$DETECTOR"
  $PY tools/track.py "$WORK/dets/$SPLIT" --seq-root "$SYNTH/bench/$SPLIT" \
    --out "$WORK/tracks/$SPLIT" --workers 2 --overwrite
  $PY tools/smooth_tracks.py "$WORK/tracks/$SPLIT" --out "$WORK/smoothed/$SPLIT"
  $PY tools/create_track_data.py --seq-root "$SYNTH/bench/$SPLIT" \
    --tracks "$WORK/$PROPOSALS/$SPLIT" --out "$WORK/trackdata/$SPLIT" --split "$SPLIT" \
    --workers 2 --overwrite
  if [ "$SPLIT" != train ]; then
    $PY tools/evaluate.py --gt "$SYNTH/bench/$SPLIT" --pred "$WORK/dets/$SPLIT" \
      --json "$WORK/dets/${SPLIT}_eval.json" --title "$DETECTOR base detections, bench $SPLIT"
    $PY tools/evaluate.py --gt "$SYNTH/bench/$SPLIT" --pred "$WORK/tracks/$SPLIT" \
      --json "$WORK/tracks/${SPLIT}_eval.json" --title "bidirectional tracks, bench $SPLIT"
  fi
done
$PY benchmarks/bench_trackdata.py --seq "$SYNTH/bench/val/synth_01001" \
  --tracks "$WORK/tracks/val/synth_01001.npz" --manifest "$WORK/trackdata/val/manifest.json" \
  --max-tracks 500 \
  || echo "[main] (track-database build-speed target missed; see the table above)"
CONFIG=configs/synthetic/ctrl_refiner_synthetic.py
REFINER="$WORK/refiner"
EPOCHS=$($PY -c "from mmengine.config import Config; print(Config.fromfile('$CONFIG').train_cfg.max_epochs)")
CKPT="$REFINER/epoch_$EPOCHS.pth"
paths() {  # --cfg-options of the refiner for evaluation split $1
  echo train_dataloader.dataset.ann_file="$WORK/trackdata/train/manifest.json" \
    val_dataloader.dataset.ann_file="$WORK/trackdata/val/manifest.json" \
    test_dataloader.dataset.ann_file="$WORK/trackdata/$1/manifest.json" \
    val_evaluator.seq_root="$SYNTH/bench/val" test_evaluator.seq_root="$SYNTH/bench/$1"
}
if [ -f "$CKPT" ] && [ "${REFINER_RETRAIN:-0}" != 1 ]; then
  echo "[main] 4/6 refiner: reusing $CKPT (REFINER_RETRAIN=1 to train again)"
else
  echo "[main] 4/6 training the refiner ($CONFIG, $EPOCHS epochs) -> $REFINER"
  # shellcheck disable=SC2046
  OMP_NUM_THREADS=2 $PY tools/train.py "$CONFIG" --work-dir "$REFINER" \
    --cfg-options $(paths val) train_cfg.val_interval=$((EPOCHS + 1))
fi
echo "[main] 4/6 points-free rescoring baseline, fitted on the train split's tracks"
$PY tools/rescore_tracks.py fit "$WORK/tracks/train" --seq-root "$SYNTH/bench/train" \
  --model "$WORK/rescorer.pkl"
for SPLIT in val test; do
  echo "[main] 5/6 $SPLIT split: refine, baselines, table -> $WORK/*/$SPLIT"
  # shellcheck disable=SC2046
  OMP_NUM_THREADS=2 $PY tools/test.py "$CONFIG" "$CKPT" --work-dir "$REFINER" \
    --cfg-options $(paths "$SPLIT") test_evaluator.out_dir="$WORK/refined/$SPLIT"
  $PY tools/rescore_tracks.py apply "$WORK/tracks/$SPLIT" --model "$WORK/rescorer.pkl" \
    --out "$WORK/rescored/$SPLIT"
  $PY tools/rescore_tracks.py apply "$WORK/smoothed/$SPLIT" --model "$WORK/rescorer.pkl" \
    --out "$WORK/smoothed_rescored/$SPLIT"
  for STAGE in refined smoothed rescored smoothed_rescored; do
    $PY tools/evaluate.py --gt "$SYNTH/bench/$SPLIT" --pred "$WORK/$STAGE/$SPLIT" \
      --json "$WORK/$STAGE/${SPLIT}_eval.json" --title "$STAGE, bench $SPLIT" >/dev/null
  done
  $PY tools/compare_results.py --reference tracks \
    --title "synthetic bench $SPLIT, detector $DETECTOR, proposals $PROPOSALS: every stage (AP/APH %, T-FN/H-FP/H-TP %, MOTA %)" \
    --stage "base detections=$WORK/dets/${SPLIT}_eval.json" \
    --stage "tracks=$WORK/tracks/${SPLIT}_eval.json" \
    --stage "smoothing=$WORK/smoothed/${SPLIT}_eval.json" \
    --stage "rescoring=$WORK/rescored/${SPLIT}_eval.json" \
    --stage "smoothing + rescoring=$WORK/smoothed_rescored/${SPLIT}_eval.json" \
    --stage "refined=$WORK/refined/${SPLIT}_eval.json" | tee "$WORK/table_$SPLIT.txt"
  echo "[main] refiner targets on $SPLIT (they are stated for test)"
  $PY benchmarks/bench_refiner.py quality --tracks "$WORK/tracks/${SPLIT}_eval.json" \
    --refined "$WORK/refined/${SPLIT}_eval.json" \
    --baseline "smoothing=$WORK/smoothed/${SPLIT}_eval.json" \
    --baseline "rescoring=$WORK/rescored/${SPLIT}_eval.json" \
    --baseline "smoothing + rescoring=$WORK/smoothed_rescored/${SPLIT}_eval.json" \
    | tail -4 || echo "[main] (refiner quality targets missed on $SPLIT; see above)"
done
echo "[main] 6/6 refiner speed"
$PY benchmarks/bench_refiner.py speed "$CONFIG" "$CKPT" \
  --manifest "$WORK/trackdata/val/manifest.json" --sequence synth_01001 --threads 2 \
  || echo "[main] (refiner speed target missed; see the table above)"
echo "[main] done: tables in $WORK/table_val.txt and $WORK/table_test.txt"
