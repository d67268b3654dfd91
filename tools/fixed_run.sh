#!/usr/bin/env bash
# A fixed short run of the whole method, for showing that a change keeps results bit-identical: a small
# synthetic VOID-style set (24 training triplets at 64x96), the four built-in teachers, three 8-step
# trainings (mondi with PoseNet, median with the true poses, the unsupervised student), and the
# evaluation of the PoseNet run's checkpoint. Writes OUT/hashes.txt: the SHA-256 of every checkpoint,
# teacher map, summary PNG, validation log and metrics file (paths inside files are made relative to OUT).
#
# Usage: tools/fixed_run.sh [--build DIR] OUT        (default build dir: build)
#   Compare two builds:  tools/fixed_run.sh --build A /tmp/a && tools/fixed_run.sh --build B /tmp/b &&
#                        diff /tmp/a/hashes.txt /tmp/b/hashes.txt
set -euo pipefail
BUILD=build
if [[ ${1:-} == --build ]]; then BUILD=$2; shift 2; fi
if [[ ${1:-} == -h || ${1:-} == --help || $# -ne 1 ]]; then sed -n '2,10p' "$0"; exit $(($# == 1 ? 0 : 2)); fi
OUT=$(realpath -m "$1")
M=$(realpath "$BUILD")/mondi
[[ -x $M ]] || { echo "fixed_run.sh: $M not found; build first (tools/build.sh)" >&2; exit 2; }
[[ ! -e $OUT ]] || { echo "fixed_run.sh: $OUT exists; give a new folder" >&2; exit 2; }
mkdir -p "$OUT"
H=64; W=96; POINTS=60; TPOINTS=30; DATA=$OUT/data
$M synth --output_path "$DATA" --seed 7 --n_train 24 --n_val 8 --n_test 8 --height $H --width $W \
  --n_points $TPOINTS $POINTS --samples_per_sequence 20 --quiet
TR=$DATA/training/void/void_train; TE=$DATA/testing/void/void_test; VA=$DATA/validation/void/void_val
TEACHERS=(nearest ip_basic_vio geodesic harmonic)
for split in train test; do
  L=$DATA/$([[ $split == train ]] && echo training || echo testing)/void/void_$split
  $M teachers --method "${TEACHERS[@]}" --image_path ${L}_image_$TPOINTS.txt --sparse_depth_path ${L}_sparse_depth_$TPOINTS.txt \
    --intrinsics_path ${L}_intrinsics_$TPOINTS.txt --output_path "$DATA/teacher_output_$split" \
    --output_list_prefix ${L}_teacher_output_$POINTS > /dev/null
done
TL=(); for t in "${TEACHERS[@]}"; do TL+=("${TR}_teacher_output_$POINTS-$t.txt"); done
COMMON=(--train_image0_path ${TR}_image_$POINTS.txt --train_sparse_depth0_path ${TR}_sparse_depth_$POINTS.txt
  --train_intrinsics0_path ${TR}_intrinsics_$POINTS.txt --train_ground_truth0_path ${TR}_ground_truth_$POINTS.txt
  --train_teacher_output0_paths "${TL[@]}"
  --val_image_path ${VA}_image_$POINTS.txt --val_sparse_depth_path ${VA}_sparse_depth_$POINTS.txt
  --val_intrinsics_path ${VA}_intrinsics_$POINTS.txt --val_ground_truth_path ${VA}_ground_truth_$POINTS.txt
  --n_height $H --n_width $W --n_batch 4 --max_steps 8
  --min_pool_sizes_sparse_to_dense_pool 5 7 9 11 13 --max_pool_sizes_sparse_to_dense_pool 15 17
  --learning_rates_depth 2e-4 --learning_schedule_depth 1000 --epoch_pose_for_ensemble 1
  --n_checkpoint 4 --n_summary 4 --seed 1 --quiet)
$M train "${COMMON[@]}" --ensemble_method mondi --checkpoint_path "$OUT/posenet" > /dev/null
$M train "${COMMON[@]}" --train_pose0_path ${TR}_pose_$POINTS.txt --use_given_pose --ensemble_method median \
  --checkpoint_path "$OUT/given" > /dev/null
$M train "${COMMON[@]}" --ensemble_method none --w_structure 0.95 --w_sparse_depth 0.6 --w_smoothness 0.04 \
  --checkpoint_path "$OUT/none" > /dev/null
$M eval --checkpoint "$OUT/posenet/last.mondi" --image_path ${TE}_image_$POINTS.txt \
  --sparse_depth_path ${TE}_sparse_depth_$POINTS.txt --intrinsics_path ${TE}_intrinsics_$POINTS.txt \
  --ground_truth_path ${TE}_ground_truth_$POINTS.txt --range void --output_csv "$OUT/test_metrics.csv" > /dev/null
sed -i "s|$OUT/|OUT/|g" "$OUT/test_metrics.csv"
# train_log.csv holds timings and path lists hold absolute paths; everything else is compared.
(cd "$OUT" && find . -type f ! -name '*.txt' ! -name 'train_log.csv' | LC_ALL=C sort | xargs sha256sum > hashes.txt)
echo "$(wc -l < "$OUT/hashes.txt") files hashed: $OUT/hashes.txt"
