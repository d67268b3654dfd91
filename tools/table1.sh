#!/usr/bin/env bash
# Reproduces the structure of the paper's Table 1 on synthetic data: one heterogeneous blind ensemble
# (the four classical teachers plus a KBNet trained here without ground truth, unsupervised with the
# true poses) and the student trained with: unsupervised loss only, mean, median, random, ours without
# beta, ours. Every run uses the same seed; the table is in the paper's units (MAE, RMSE in mm; iMAE,
# iRMSE in 1/km) on the held-out synthetic test set, VOID protocol.
#
# Usage: tools/table1.sh [--out DIR] [--steps N] [--teacher_steps N] [--seed N]
#   --seed: training seed of the KBNet teacher and of every student (default 1); the data is fixed.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=runs/table1; STEPS=600; TSTEPS=600; SEED=1
while (($#)); do
  case "$1" in
    --out) OUT="$2"; shift ;;
    --steps) STEPS="$2"; shift ;;
    --teacher_steps) TSTEPS="$2"; shift ;;
    --seed) SEED="$2"; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "table1.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
tools/setup-deps.sh
tools/build.sh
MONDI=build/mondi
H=96; W=128; POINTS=120; TPOINTS=60; BATCH=4
DATA=$OUT/data
$MONDI synth --output_path "$DATA" --seed 11 --n_train 300 --n_val 20 --n_test 60 --height $H --width $W \
  --n_points $TPOINTS $POINTS --quiet
TR=$DATA/training/void/void_train; VA=$DATA/validation/void/void_val; TE=$DATA/testing/void/void_test
lists() {  # student inputs of split $1 ($TR, $VA or $TE)
  echo --image_path "$1_image_$POINTS.txt" --sparse_depth_path "$1_sparse_depth_$POINTS.txt" \
    --intrinsics_path "$1_intrinsics_$POINTS.txt"
}
MODEL=(--min_pool_sizes_sparse_to_dense_pool 5 7 9 11 13 --max_pool_sizes_sparse_to_dense_pool 15 17
  --n_height $H --n_width $W --n_batch $BATCH --learning_rates_depth 2e-4 --learning_schedule_depth 1000 --seed $SEED)
TRAIN=(--train_image0_path ${TR}_image_$POINTS.txt --train_sparse_depth0_path ${TR}_sparse_depth_$POINTS.txt
  --train_intrinsics0_path ${TR}_intrinsics_$POINTS.txt --train_ground_truth0_path ${TR}_ground_truth_$POINTS.txt
  --train_pose0_path ${TR}_pose_$POINTS.txt --use_given_pose --epoch_pose_for_ensemble 1
  --val_image_path ${VA}_image_$POINTS.txt --val_sparse_depth_path ${VA}_sparse_depth_$POINTS.txt
  --val_intrinsics_path ${VA}_intrinsics_$POINTS.txt --val_ground_truth_path ${VA}_ground_truth_$POINTS.txt)

# Unsupervised training uses KBNet's recipe (w_structure 0.95, w_sparse_depth 0.6, w_smoothness 0.04):
# with the MonDi scripts' w_sparse_depth = w_smoothness = 0 the photometric loss alone collapses to the
# far depth bound on these small synthetic images.
UNSUP=(--w_structure 0.95 --w_sparse_depth 0.6 --w_smoothness 0.04)
# The learned teacher: KBNet, unsupervised with the true poses.
if [[ ! -f $OUT/teacher_kbnet/last.mondi ]]; then
  $MONDI train "${TRAIN[@]}" "${MODEL[@]}" "${UNSUP[@]}" --model kbnet --ensemble_method none --max_steps $TSTEPS \
    --n_checkpoint $TSTEPS --n_summary 0 --checkpoint_path "$OUT/teacher_kbnet"
fi
CLASSICAL=(nearest ip_basic_vio geodesic harmonic)
for split in "$TR" "$TE"; do
  $MONDI teachers --method "${CLASSICAL[@]}" --image_path ${split}_image_$TPOINTS.txt \
    --sparse_depth_path ${split}_sparse_depth_$TPOINTS.txt --intrinsics_path ${split}_intrinsics_$TPOINTS.txt \
    --output_path "$DATA/teacher_output_$(basename "$split")" --output_list_prefix ${split}_teacher_output_$POINTS --skip_existing
  $MONDI teachers --checkpoint "$OUT/teacher_kbnet/last.mondi" --checkpoint_name kbnet --image_path ${split}_image_$TPOINTS.txt \
    --sparse_depth_path ${split}_sparse_depth_$TPOINTS.txt --intrinsics_path ${split}_intrinsics_$TPOINTS.txt \
    --output_path "$DATA/teacher_output_$(basename "$split")" --output_list_prefix ${split}_teacher_output_$POINTS --skip_existing
done
TEACHERS=("${CLASSICAL[@]}" kbnet)
TL=(); for t in "${TEACHERS[@]}"; do TL+=("${TR}_teacher_output_$POINTS-$t.txt"); done
TABLE=$OUT/table1.md
{
  echo "| method (heterogeneous ensemble: ${TEACHERS[*]}) | MAE | RMSE | iMAE | iRMSE |"
  echo "|---|---:|---:|---:|---:|"
} > "$TABLE"
for m in none mean median random mondi_no_beta mondi; do
  EXTRA=(); [[ $m == none ]] && EXTRA=("${UNSUP[@]}")
  [[ -f $OUT/$m/last.mondi ]] || $MONDI train "${TRAIN[@]}" "${MODEL[@]}" "${EXTRA[@]}" --ensemble_method $m \
    --train_teacher_output0_paths "${TL[@]}" --max_steps $STEPS --n_checkpoint $STEPS --n_summary $STEPS \
    --checkpoint_path "$OUT/$m"
  $MONDI eval --checkpoint "$OUT/$m/last.mondi" $(lists "$TE") --ground_truth_path ${TE}_ground_truth_$POINTS.txt \
    --range void --append_markdown "$TABLE" --label "$m" > "$OUT/$m/test_eval.txt"
done
for t in "${TEACHERS[@]}"; do
  $MONDI eval --prediction_path ${TE}_teacher_output_$POINTS-$t.txt --ground_truth_path ${TE}_ground_truth_$POINTS.txt \
    --range void --append_markdown "$TABLE" --label "teacher: $t" > /dev/null
done
cat "$TABLE"
