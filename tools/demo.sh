#!/usr/bin/env bash
# The README's main command. On a fresh Debian 12 machine: installs the dependencies, builds, generates
# a synthetic VOID-style dataset, runs the built-in teachers, trains the student three times — with
# monitored distillation, with the mean ensemble, and with the unsupervised loss only — evaluates all
# three on the held-out synthetic test set and prints the table. One labelled PNG per summary step
# (teachers, distilled depth, winning teacher, monitor Q, student output, error, with colour bars)
# lands in runs/demo*/<method>/summaries/step<N>.png.
#
# Usage: tools/demo.sh [--quick] [--out DIR]
#   --quick   a few-minute variant (smaller data, fewer steps), used by CI-style smoke runs
set -euo pipefail
cd "$(dirname "$0")/.."
QUICK=0
OUT=""
while (($#)); do
  case "$1" in
    --quick) QUICK=1 ;;
    --out) OUT="$2"; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "demo.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done

tools/setup-deps.sh
tools/build.sh
MONDI=build/mondi

# POINTS: sparse points the student sees (about 1% of the pixels); TPOINTS: the subset the teachers were
# computed from. Teachers that reproduce the student's sparse input exactly would make the code's
# beta = 1 - exp(-alpha Z) vanish (Z = 0 for the nearest-neighbour teacher) and win every pixel; network
# teachers never do, so here they see a sparser sensor (the synthetic point sets are nested).
if ((QUICK)); then
  OUT=${OUT:-runs/demo-quick}; N_TRAIN=24; N_TEST=8; H=64; W=96; STEPS=${DEMO_STEPS:-40}; BATCH=4; POINTS=60; TPOINTS=30
else
  OUT=${OUT:-runs/demo}; N_TRAIN=200; N_TEST=40; H=96; W=128; STEPS=${DEMO_STEPS:-400}; BATCH=4; POINTS=120; TPOINTS=60
fi
DATA=$OUT/data
mkdir -p "$OUT"
echo "== 1/4 synthetic data: $N_TRAIN training triplets, $N_TEST test frames at ${H}x${W} -> $DATA"
$MONDI synth --output_path "$DATA" --seed 7 --n_train $N_TRAIN --n_val $N_TEST --n_test $N_TEST \
  --height $H --width $W --n_points $TPOINTS $POINTS --samples_per_sequence 20 --quiet
TR=$DATA/training/void/void_train
TE=$DATA/testing/void/void_test
VA=$DATA/validation/void/void_val

echo "== 2/4 built-in teachers on the training set"
TEACHERS=(nearest ip_basic_vio geodesic harmonic)
for split in train test; do
  L=$DATA/$([[ $split == train ]] && echo training || echo testing)/void/void_$split
  $MONDI teachers --method "${TEACHERS[@]}" --image_path ${L}_image_$TPOINTS.txt \
    --sparse_depth_path ${L}_sparse_depth_$TPOINTS.txt --intrinsics_path ${L}_intrinsics_$TPOINTS.txt \
    --output_path "$DATA/teacher_output_$split" --output_list_prefix ${L}_teacher_output_$POINTS --skip_existing
done
TLISTS=()
for t in "${TEACHERS[@]}"; do TLISTS+=("${TR}_teacher_output_$POINTS-$t.txt"); done

echo "== 3/4 training the student: mondi, mean ensemble, unsupervised only ($STEPS steps each)"
COMMON=(--train_image0_path ${TR}_image_$POINTS.txt --train_sparse_depth0_path ${TR}_sparse_depth_$POINTS.txt
  --train_intrinsics0_path ${TR}_intrinsics_$POINTS.txt --train_ground_truth0_path ${TR}_ground_truth_$POINTS.txt
  --train_pose0_path ${TR}_pose_$POINTS.txt --use_given_pose
  --train_teacher_output0_paths "${TLISTS[@]}"
  --val_image_path ${VA}_image_$POINTS.txt --val_sparse_depth_path ${VA}_sparse_depth_$POINTS.txt
  --val_intrinsics_path ${VA}_intrinsics_$POINTS.txt --val_ground_truth_path ${VA}_ground_truth_$POINTS.txt
  --n_height $H --n_width $W --n_batch $BATCH --max_steps $STEPS
  --min_pool_sizes_sparse_to_dense_pool 5 7 9 11 13 --max_pool_sizes_sparse_to_dense_pool 15 17
  --learning_rates_depth 2e-4 --learning_schedule_depth 1000 --epoch_pose_for_ensemble 1
  --n_checkpoint $((STEPS / 2)) --n_summary $((STEPS / 2)) --seed 1)
# "none" is the student trained with the unsupervised loss only. With the MonDi scripts' weights
# (w_sparse_depth 0, w_smoothness 0) photometric loss alone collapses to the far depth bound within a few
# hundred steps here, so it uses KBNet's unsupervised recipe (w_structure 0.95, w_sparse_depth 0.6,
# w_smoothness 0.04), the loss the reference's unsupervised teachers were trained with.
UNSUP=(--w_structure 0.95 --w_sparse_depth 0.6 --w_smoothness 0.04)
for m in mondi mean none; do
  EXTRA=(); [[ $m == none ]] && EXTRA=("${UNSUP[@]}")
  $MONDI train "${COMMON[@]}" "${EXTRA[@]}" --ensemble_method $m --checkpoint_path "$OUT/$m"
  $MONDI plot --run "$OUT/$m" > /dev/null
done

echo "== 4/4 evaluation on the held-out test set (VOID protocol, 0.2-5 m)"
TABLE=$OUT/results.md
{
  echo "| trained with | MAE (mm) | RMSE (mm) | iMAE (1/km) | iRMSE (1/km) |"
  echo "|---|---:|---:|---:|---:|"
} > "$TABLE"
TEST_TEACHERS=()
for t in "${TEACHERS[@]}"; do TEST_TEACHERS+=("${TE}_teacher_output_$POINTS-$t.txt"); done
for m in mondi mean none; do
  $MONDI eval --checkpoint "$OUT/$m/last.mondi" --image_path ${TE}_image_$POINTS.txt \
    --sparse_depth_path ${TE}_sparse_depth_$POINTS.txt --intrinsics_path ${TE}_intrinsics_$POINTS.txt \
    --ground_truth_path ${TE}_ground_truth_$POINTS.txt --range void --output_csv "$OUT/$m/test_metrics.csv" \
    --teacher_paths "${TEST_TEACHERS[@]}" --append_markdown "$TABLE" --label "student, $m" \
    --montage "$OUT/$m/test_montage.png" | tee "$OUT/$m/test_eval.txt"
done
for t in "${TEACHERS[@]}"; do
  $MONDI eval --prediction_path ${TE}_teacher_output_$POINTS-$t.txt --ground_truth_path ${TE}_ground_truth_$POINTS.txt \
    --range void --append_markdown "$TABLE" --label "teacher: $t ($TPOINTS points)" > /dev/null
done
$MONDI eval --selection_stats "$OUT/mondi/selection_stats.csv" --selection_histogram "$OUT/mondi/selection_histogram.png"
echo
cat "$TABLE"
echo
echo "summaries: $OUT/{mondi,mean,none}/summaries/step<N>.png  test frames: $OUT/*/test_montage.png  charts: $OUT/*/plots/  logs: $OUT/*/train_log.csv  table: $TABLE"
