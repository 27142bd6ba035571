#!/usr/bin/env bash
# The stage-by-stage benchmark of the synthetic bench (the main job before the one-command auto-labeller;
# the main job, tools/run_main.sh, now runs the same chain through tools/autolabel.py). It keeps
# what auto-labelling does not: every stage as its own CLI with its outputs on disk, the
# ablations (refined without TTA, TCO with one GT box per track), the refiner's and the
# post-processing's quality targets and the refiner's speed benchmark. Stages, end to end:
#   (PandaSet's conversion and statistics: tools/run_main.sh)
#   1. the synthetic benchmark: generate (or reuse) the `bench` preset (train / val / test);
#   2. per split: simulated base detections (DETECTOR preset, default waymo_offline_v3),
#      bidirectional immortal tracking, the points-free baselines (temporal smoothing; the
#      rescoring classifier fitted on the train split's tracks; smoothing of the rescored
#      tracks) and the track databases of the refiner's proposals; val and test are scored;
#   3. train the track-centric refiner on the train split (configs/synthetic/
#      ctrl_refiner_synthetic.py; reused when its final checkpoint exists, REFINER_RETRAIN=1
#      trains again);
#   4. per evaluation split (val, then test): refine; post-process: refine again
#      with Track TTA (double flip), remove empty boxes, TCO automatic and with one GT box per
#      track (the semi-automatic setting); one all-stages table, the refiner's quality
#      targets and the post-processing targets (benchmarks/bench_postprocess.py);
#   5. the refiner's speed benchmark.
# Val is for choosing; test is reported. BENCH=bench_v1 DETECTOR=waymo_offline reproduces the
# v1 world and detector (WORK=work_dirs/main/waymo_offline_tracks);
# PROPOSALS chooses the refiner's proposals (the tracks its databases are built from):
# smoothed_rescored (default: the best points-free baseline, smoothing of the rescored
# tracks; the train split's tracks are rescored by 2-fold cross-fitting), smoothed, or
# tracks (the raw tracker output, as the paper). TRACKER=paper tracks with the paper's
# settings (PAPER_SETTINGS; work dir suffix _paper_tracker) instead of our defaults.
# The refiner checkpoint is reused only when it was trained on the same train proposals.
set -euo pipefail
cd "$(dirname "$0")/.."  # the repository root
bash tools/install.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
SYNTH=${SYNTH:-data/synthetic}
BENCH=${BENCH:-bench}
DETECTOR=${DETECTOR:-waymo_offline_v3}
PROPOSALS=${PROPOSALS:-smoothed_rescored}
TRACKER=${TRACKER:-default}
case "$TRACKER" in default|paper) ;;
  *) echo "TRACKER must be default (our settings) or paper"; exit 2;; esac
case "$PROPOSALS" in tracks|smoothed|smoothed_rescored) ;;
  *) echo "PROPOSALS must be tracks, smoothed or smoothed_rescored"; exit 2;; esac
WORK=${WORK:-work_dirs/main/${DETECTOR}_$PROPOSALS}
[ "$BENCH" = bench ] || WORK=${WORK}_$BENCH
[ "$TRACKER" = default ] || WORK=${WORK}_${TRACKER}_tracker
PY=.venv/bin/python
echo "[main] 1/5 synthetic benchmark -> $SYNTH/$BENCH (cached after the first run)"
$PY tools/dataset_converters/synth.py --preset "$BENCH" --out "$SYNTH" --workers 2
for SPLIT in train val test; do
  echo "[main] 2/5 $SPLIT split: $DETECTOR detections, tracks, track databases -> $WORK/*/$SPLIT"
  $PY tools/dataset_converters/simulate_detections.py "$SYNTH/$BENCH/$SPLIT" --out "$WORK/dets/$SPLIT" \
    --preset "$DETECTOR"
  $PY tools/stage_tools/track.py "$WORK/dets/$SPLIT" --seq-root "$SYNTH/$BENCH/$SPLIT" \
    --out "$WORK/tracks/$SPLIT" --workers 2 --overwrite --settings "$TRACKER"
  $PY tools/stage_tools/smooth_tracks.py "$WORK/tracks/$SPLIT" --out "$WORK/smoothed/$SPLIT"
  if [ "$SPLIT" = train ]; then
    $PY tools/stage_tools/rescore_tracks.py crossfit "$WORK/tracks/train" \
      --seq-root "$SYNTH/$BENCH/train" --out "$WORK/rescored/train" --model "$WORK/rescorer.pkl"
  else
    $PY tools/stage_tools/rescore_tracks.py apply "$WORK/tracks/$SPLIT" --model "$WORK/rescorer.pkl" \
      --out "$WORK/rescored/$SPLIT"
  fi
  $PY tools/stage_tools/smooth_tracks.py "$WORK/rescored/$SPLIT" --out "$WORK/smoothed_rescored/$SPLIT"
  $PY tools/dataset_converters/create_track_data.py --seq-root "$SYNTH/$BENCH/$SPLIT" \
    --tracks "$WORK/$PROPOSALS/$SPLIT" --out "$WORK/trackdata/$SPLIT" --split "$SPLIT" \
    --workers 2 --overwrite
  if [ "$SPLIT" != train ]; then
    $PY tools/analysis_tools/evaluate.py --gt "$SYNTH/$BENCH/$SPLIT" --pred "$WORK/dets/$SPLIT" \
      --json "$WORK/dets/${SPLIT}_eval.json" --title "$DETECTOR base detections, bench $SPLIT"
    $PY tools/analysis_tools/evaluate.py --gt "$SYNTH/$BENCH/$SPLIT" --pred "$WORK/tracks/$SPLIT" \
      --json "$WORK/tracks/${SPLIT}_eval.json" --title "bidirectional tracks, bench $SPLIT"
  fi
done
$PY benchmarks/bench_trackdata.py --seq "$SYNTH/$BENCH/val/synth_01001" \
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
    val_evaluator.seq_root="$SYNTH/$BENCH/val" test_evaluator.seq_root="$SYNTH/$BENCH/$1"
}
# the checkpoint is reused only if it was trained on the same proposals (their files' bytes)
TRAIN_KEY=$(cat "$WORK/$PROPOSALS/train"/*.npz | sha256sum | cut -c1-16)
if [ -f "$CKPT" ] && [ "${REFINER_RETRAIN:-0}" != 1 ] \
    && [ "$(cat "$REFINER/trained_on" 2>/dev/null)" = "$TRAIN_KEY" ]; then
  echo "[main] 3/5 refiner: reusing $CKPT (trained on these proposals; REFINER_RETRAIN=1 to train again)"
else
  echo "[main] 3/5 training the refiner ($CONFIG, $EPOCHS epochs) -> $REFINER"
  # shellcheck disable=SC2046
  OMP_NUM_THREADS=2 $PY tools/train.py "$CONFIG" --work-dir "$REFINER" \
    --cfg-options $(paths val) train_cfg.val_interval=$((EPOCHS + 1))
  echo "$TRAIN_KEY" > "$REFINER/trained_on"
fi
for SPLIT in val test; do
  echo "[main] 4/5 $SPLIT split: refine, score every stage, table -> $WORK/*/$SPLIT"
  T0=$SECONDS
  # shellcheck disable=SC2046
  OMP_NUM_THREADS=2 $PY tools/test.py "$CONFIG" "$CKPT" --work-dir "$REFINER" \
    --cfg-options $(paths "$SPLIT") test_evaluator.out_dir="$WORK/refined/$SPLIT"
  REFINE_S=$((SECONDS - T0))
  echo "[main] 4/5 $SPLIT split: Track TTA (4 views), empty-box removal, TCO -> $WORK/post_*/$SPLIT"
  T0=$SECONDS
  # shellcheck disable=SC2046
  OMP_NUM_THREADS=2 $PY tools/test.py "$CONFIG" "$CKPT" --work-dir "$REFINER" --tta \
    --cfg-options $(paths "$SPLIT") test_evaluator.out_dir="$WORK/refined_tta/$SPLIT"
  echo "{\"refine_s\": $REFINE_S, \"tta_s\": $((SECONDS - T0))}" > "$WORK/refined_tta/${SPLIT}_time.json"
  SEQS="$SYNTH/$BENCH/$SPLIT"
  $PY tools/stage_tools/postprocess.py "$WORK/refined_tta/$SPLIT" --seq-root "$SEQS" --config "$CONFIG" \
    --steps empty --out "$WORK/post_empty/$SPLIT" --json "$WORK/post_empty/${SPLIT}_stats.json"
  $PY tools/stage_tools/postprocess.py "$WORK/post_empty/$SPLIT" --seq-root "$SEQS" --config "$CONFIG" \
    --steps tco --out "$WORK/post_tco/$SPLIT" --json "$WORK/post_tco/${SPLIT}_stats.json"
  $PY tools/stage_tools/postprocess.py "$WORK/post_empty/$SPLIT" --seq-root "$SEQS" --config "$CONFIG" \
    --steps tco --gt-base --out "$WORK/post_tco_gt/$SPLIT" \
    --json "$WORK/post_tco_gt/${SPLIT}_stats.json"
  for STAGE in refined smoothed rescored smoothed_rescored refined_tta post_empty post_tco \
      post_tco_gt; do
    $PY tools/analysis_tools/evaluate.py --gt "$SYNTH/$BENCH/$SPLIT" --pred "$WORK/$STAGE/$SPLIT" \
      --json "$WORK/$STAGE/${SPLIT}_eval.json" --title "$STAGE, bench $SPLIT" >/dev/null
  done
  $PY tools/analysis_tools/compare_results.py --reference tracks \
    --title "synthetic bench $SPLIT, detector $DETECTOR, proposals $PROPOSALS: every stage (AP/APH %, T-FN/H-FP/H-TP %, MOTA %)" \
    --stage "base detections=$WORK/dets/${SPLIT}_eval.json" \
    --stage "tracks=$WORK/tracks/${SPLIT}_eval.json" \
    --stage "smoothing=$WORK/smoothed/${SPLIT}_eval.json" \
    --stage "rescoring=$WORK/rescored/${SPLIT}_eval.json" \
    --stage "smoothing + rescoring=$WORK/smoothed_rescored/${SPLIT}_eval.json" \
    --stage "refined=$WORK/refined/${SPLIT}_eval.json" \
    --stage "+ TTA=$WORK/refined_tta/${SPLIT}_eval.json" \
    --stage "+ empty removal=$WORK/post_empty/${SPLIT}_eval.json" \
    --stage "+ TCO (auto)=$WORK/post_tco/${SPLIT}_eval.json" \
    --stage "+ TCO (one GT box)=$WORK/post_tco_gt/${SPLIT}_eval.json" \
    | tee "$WORK/table_$SPLIT.txt"
  echo "[main] refiner targets on $SPLIT (they are stated for test)"
  $PY benchmarks/bench_refiner.py quality --tracks "$WORK/tracks/${SPLIT}_eval.json" \
    --refined "$WORK/refined/${SPLIT}_eval.json" \
    --baseline "smoothing=$WORK/smoothed/${SPLIT}_eval.json" \
    --baseline "rescoring=$WORK/rescored/${SPLIT}_eval.json" \
    --baseline "smoothing + rescoring=$WORK/smoothed_rescored/${SPLIT}_eval.json" \
    | tail -4 || echo "[main] (refiner quality targets missed on $SPLIT; see above)"
  echo "[main] post-processing targets on $SPLIT"
  $PY benchmarks/bench_postprocess.py --refined "$WORK/refined/${SPLIT}_eval.json" \
    --tta "$WORK/refined_tta/${SPLIT}_eval.json" --empty "$WORK/post_empty/${SPLIT}_eval.json" \
    --tco-auto "$WORK/post_tco/${SPLIT}_eval.json" \
    --tco-gt "$WORK/post_tco_gt/${SPLIT}_eval.json" \
    --tco-stats "$WORK/post_tco/${SPLIT}_stats.json" \
    --tta-time "$WORK/refined_tta/${SPLIT}_time.json" | tee "$WORK/post_$SPLIT.txt" \
    || echo "[main] (post-processing targets missed on $SPLIT; see above)"
done
echo "[main] 5/5 refiner speed"
$PY benchmarks/bench_refiner.py speed "$CONFIG" "$CKPT" \
  --manifest "$WORK/trackdata/val/manifest.json" --sequence synth_01001 --threads 2 \
  || echo "[main] (refiner speed target missed; see the table above)"
echo "[main] done: tables in $WORK/table_val.txt and $WORK/table_test.txt"
