#!/usr/bin/env bash
# The same rows as tools/native_table.sh on a real RGB-D sequence from the TUM RGB-D benchmark (Kinect,
# 640x480, motion-capture poses; Sturm et al., IROS 2012, CC BY 4.0), cloned from a public repository that
# ships it whole:
#   fr1_xyz  (default) the camera slides along its three axes over a desk, 798 frames; from leoneed03/GDR
#   fr1_rpy  the camera turns about its three axes over a desk, 723 frames; from jmstark/gpu_odometry
# The sequence is split by time into training, validation and test frames; the student learns with
# PoseNet and the built-in teachers, and is tested on the later frames.
#
# Usage: tools/real_table.sh [--sequence S] [--source URL_OR_GIT_DIR] [--out DIR] [--results DIR]
#                            [--ensembles "E..."] [--rows "R..."] [--seeds "S..."] [--epochs N]
#                            [--skip_setup] [--prepare_only]
#   --sequence: fr1_xyz or fr1_rpy (default fr1_xyz)
#   --source:  where to clone the sequence's repository from (default its GitHub address); whatever
#              the source, the checkout is pinned to one commit per sequence
#   --out:     working folder (default runs/real-SEQUENCE; never committed)
#   --results: where runs.csv, congruence.csv, validation.csv and table.md go
#              (default docs/results/real-SEQUENCE)
#   --ensembles: classical (the four built-in teachers) and/or unsupervised (those and a KBNet trained
#              here without ground truth) (default: both)
#   --rows:    any of none mean median random mondi_no_beta mondi mean_no_unsup, and the diagnostic
#              rows mondi_full_unsup and mondi_monitored (default: all but the diagnostic rows)
#   --seeds:   student seeds (default "1 2 3")
#   --epochs:  epochs of about 60 steps (default 10; the reference schedule is scaled to it)
#   --prepare_only: clone, split, import and run the classical teachers, then stop
# docs/native-table.md describes both tables.
set -euo pipefail
cd "$(dirname "$0")/.."
SEQ=fr1_xyz; SOURCE=; OUT=; RESULTS=; ROWS="none mean median random mondi_no_beta mondi mean_no_unsup"
SEEDS="1 2 3"; EPOCHS=10; SETUP=1; ENSEMBLES="classical unsupervised"; PREPARE_ONLY=0
while (($#)); do
  case "$1" in
    --sequence) SEQ="$2"; shift ;;
    --source) SOURCE="$2"; shift ;;
    --out) OUT="$2"; shift ;;
    --results) RESULTS="$2"; shift ;;
    --rows) ROWS="$2"; shift ;;
    --seeds) SEEDS="$2"; shift ;;
    --epochs) EPOCHS="$2"; shift ;;
    --skip_setup) SETUP=0 ;;
    --ensembles) ENSEMBLES="$2"; shift ;;
    --prepare_only) PREPARE_ONLY=1 ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "real_table.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
# Per sequence: the repository, its pinned commit, and the sequence's folder and image folders in it
# (the lists name rgb/... and depth/..., which is where the script links them).
case "$SEQ" in
  fr1_xyz) URL=https://github.com/leoneed03/GDR; PIN=d6cdee259a3e5808df462d4233e57c3708a87cf3
           DIR=test_siftgpu/data/rgbdoffice; RGB=rgb_original; DEPTH=depth_original ;;
  fr1_rpy) URL=https://github.com/jmstark/gpu_odometry; PIN=aec7c853676c7d809d9fd89e728c3f54b725a63e
           DIR=data; RGB=rgb; DEPTH=depth ;;
  *) echo "real_table.sh: --sequence: unknown '$SEQ' (fr1_xyz or fr1_rpy)" >&2; exit 2 ;;
esac
SOURCE=${SOURCE:-$URL}; OUT=${OUT:-runs/real-$SEQ}; RESULTS=${RESULTS:-docs/results/real-$SEQ}
for e in $ENSEMBLES; do
  [[ $e =~ ^(classical|unsupervised)$ ]] || { echo "real_table.sh: --ensembles: unknown '$e'" >&2; exit 2; }
done
source tools/table_rows.sh
check_table_args real_table.sh
if ((SETUP)); then tools/setup-deps.sh; tools/build.sh; fi
MONDI=build/mondi
PY=/usr/bin/python3
mkdir -p "$OUT" "$RESULTS"

SRC=$OUT/repository
if [[ ! -d $SRC/.git ]]; then
  echo "== cloning $SOURCE (about 500 MB) -> $SRC"
  rm -rf "$SRC"
  git clone -q --no-checkout "$SOURCE" "$SRC"
fi
if [[ ! -f $SRC/.checked_out ]]; then
  git -C "$SRC" checkout -q "$PIN" -- "$DIR/rgb.txt" "$DIR/depth.txt" "$DIR/groundtruth.txt" "$DIR/$RGB" "$DIR/$DEPTH"
  touch "$SRC/.checked_out"
fi
SEQ_DIR=$OUT/sequence
if [[ ! -f $SEQ_DIR/.complete ]]; then
  rm -rf "$SEQ_DIR"; mkdir -p "$SEQ_DIR"
  top=$(cd "$SRC/$DIR" && pwd)
  for f in rgb.txt depth.txt groundtruth.txt; do ln -s "$top/$f" "$SEQ_DIR/$f"; done
  ln -s "$top/$RGB" "$SEQ_DIR/rgb"; ln -s "$top/$DEPTH" "$SEQ_DIR/depth"
  touch "$SEQ_DIR/.complete"
fi

# Time split of the frames (30 Hz): the first 62% train, a gap, 5% validation, a gap, the last
# 30% test. The gaps are wider than the triplet spacing, so no test or validation frame is a training
# triplet's neighbour.
DELTA=3; POINTS=1500; TPOINTS=500; CROP_H=224; CROP_W=288; BATCH=4
# TUM fr1 calibration (the repository ships none): the Kinect's colour camera, distortion not modelled.
K=(--fx 517.3 --fy 516.5 --cx 318.6 --cy 255.3)
if [[ ! -f $OUT/split/.complete ]]; then
  rm -rf "$OUT/split"
  $PY tools/tum_time_split.py "$SEQ_DIR" "$OUT/split" --train 0.62 --val 0.05 --gap 8
  touch "$OUT/split/.complete"
fi
for part in train val test; do
  [[ -f $OUT/void_$part/.complete ]] && continue
  rm -rf "$OUT/void_$part"
  singles=all; [[ $part == train ]] && singles=none
  $MONDI import-rgbd --input "$OUT/split/$part" --output "$OUT/void_$part" --format tum --sequence ${SEQ}_$part \
    --delta $DELTA --n_points $POINTS --nested_points $TPOINTS --singles $singles "${K[@]}" --quiet
  touch "$OUT/void_$part/.complete"
done
TR=$OUT/void_train; VA=$OUT/void_val; TE=$OUT/void_test
# Every second training triplet, so that an epoch is as long as the synthetic table's.
if [[ ! -f $TR/.halved ]]; then
  for f in "$TR"/train_*.txt; do awk 'NR % 2 == 1' "$f" > "${f%.txt}_half.txt"; done
  touch "$TR/.halved"
fi
N_TRAIN=$(wc -l < "$TR/train_image_half.txt")
STEPS=$(( EPOCHS * ((N_TRAIN + BATCH - 1) / BATCH) ))
scale() { local e=$(( ($1 * EPOCHS + 25) / 50 )); ((e < 1)) && e=1; echo $e; }
LR_SCHEDULE="$(scale 15) $(scale 20) $EPOCHS"; WARMUP_EPOCH=$(( $(scale 10) + 1 ))
CONFIG="tum-${SEQ//_/}-d${DELTA}-crop${CROP_H}x${CROP_W}-b${BATCH}-n${N_TRAIN}-e${EPOCHS}-p${POINTS}-t${TPOINTS}"

TRAIN=(--train_image0_path $TR/train_image_half.txt --train_sparse_depth0_path $TR/train_sparse_depth_half.txt
  --train_intrinsics0_path $TR/train_intrinsics_half.txt --train_ground_truth0_path $TR/train_ground_truth_half.txt
  --val_image_path $VA/test_image.txt --val_sparse_depth_path $VA/test_sparse_depth.txt
  --val_intrinsics_path $VA/test_intrinsics.txt --val_ground_truth_path $VA/test_ground_truth.txt
  --n_height $CROP_H --n_width $CROP_W --n_batch $BATCH --learning_rates_depth 5e-4 2e-4 5e-5
  --learning_schedule_depth $LR_SCHEDULE --epoch_pose_for_ensemble $WARMUP_EPOCH --max_steps $STEPS
  --n_checkpoint $(( (N_TRAIN + BATCH - 1) / BATCH )) --n_summary $STEPS --quiet)
UNSUP=(--w_structure 0.95 --w_sparse_depth 0.6 --w_smoothness 0.04)

echo "== teachers (from the nested $TPOINTS-point subset)"
CLASSICAL=(nearest ip_basic_vio geodesic harmonic)
teacher_maps() {  # teacher flags..., for the half training list and the test frames
  $MONDI teachers "$@" --image_path $TR/train_image_half.txt --sparse_depth_path $TR/train_sparse_depth_${TPOINTS}_half.txt \
    --intrinsics_path $TR/train_intrinsics_half.txt --output_path $TR/teachers --output_list_prefix $TR/train_teacher_output \
    --skip_existing > /dev/null
  $MONDI teachers "$@" --image_path $TE/test_image.txt --sparse_depth_path $TE/test_sparse_depth_$TPOINTS.txt \
    --intrinsics_path $TE/test_intrinsics.txt --output_path $TE/teachers --output_list_prefix $TE/test_teacher_output \
    --skip_existing > /dev/null
}
teacher_maps --method "${CLASSICAL[@]}"
if ((PREPARE_ONLY)); then
  echo "prepared: $N_TRAIN training triplets, $(wc -l < $VA/test_image.txt) validation and $(wc -l < $TE/test_image.txt) test frames; configuration $CONFIG"
  exit 0
fi
# The learned unsupervised teacher: KBNet trained here on the training frames, with PoseNet.
if [[ " $ENSEMBLES " == *" unsupervised "* ]]; then
  if [[ ! -f $OUT/teachers/kbnet_unsup/last.mondi ]]; then
    $MONDI train "${TRAIN[@]}" --model kbnet --ensemble_method none "${UNSUP[@]}" --seed 1 \
      --checkpoint_path "$OUT/teachers/kbnet_unsup"
  fi
  teacher_maps --checkpoint "$OUT/teachers/kbnet_unsup/last.mondi" --checkpoint_name kbnet_unsup
fi
COMMIT=$(git rev-parse --short=12 HEAD 2>/dev/null || echo unknown)
STUDENT=("${TRAIN[@]}")
TEST=(--image_path $TE/test_image.txt --sparse_depth_path $TE/test_sparse_depth.txt --intrinsics_path $TE/test_intrinsics.txt)
GT_EVAL=(--range void --ground_truth_path $TE/test_ground_truth.txt)
for ens in $ENSEMBLES; do
  TEACHERS=("${CLASSICAL[@]}"); [[ $ens == unsupervised ]] && TEACHERS+=(kbnet_unsup)
  TL=(); TEST_TL=(); MAPS=()
  for t in "${TEACHERS[@]}"; do
    TL+=("$TR/train_teacher_output-$t.txt"); TEST_TL+=("$TE/test_teacher_output-$t.txt")
    MAPS+=("$TR/teachers/$t" "$TE/teachers/$t")
  done
  run_rows real_$ens "$(teacher_hash "${MAPS[@]}")"
  for t in "${TEACHERS[@]}"; do record_teacher "$t" "$TE/test_teacher_output-$t.txt"; done
done
$PY tools/native_table.py render --results "$RESULTS" --title "Real-sequence tables (TUM RGB-D $SEQ)" \
  --test_set "the test frames (the last 30% of the sequence, after a gap)"
echo "table: $RESULTS/table.md"
