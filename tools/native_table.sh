#!/usr/bin/env bash
# The structure of the paper's Tables 1 and 2 at the architecture's own scale: 480x640 synthetic rooms,
# students trained on native-scale crops with the reference's sparse-to-dense pool sizes, three blind
# ensembles (unsupervised, supervised, heterogeneous), every row over several seeds.
#
# Usage: tools/native_table.sh [--out DIR] [--results DIR] [--ensembles "E..."] [--rows "R..."]
#                              [--seeds "S..."] [--epochs N] [--teacher_epochs N] [--skip_setup] [--smoke]
#   --out:       working folder: data, teacher maps, runs (default runs/native; never committed)
#   --results:   where runs.csv, congruence.csv, validation.csv and table.md go (default docs/results/native)
#   --ensembles: any of unsupervised supervised heterogeneous (default: all three, in that order)
#   --rows:      any of none mean median random mondi_no_beta mondi mean_no_unsup, and the diagnostic
#                rows mondi_full_unsup and mondi_monitored (default: all but the diagnostic rows)
#   --seeds:     student seeds (default "1 2 3"); data and teachers are fixed
#   --epochs:    student epochs of 60 steps (default 10; the reference's 50-epoch schedule is scaled to it)
#   --teacher_epochs: epochs of the learned teachers (default 10, the same scaled schedule); teachers are
#                trained once per value and shared by every student configuration
#   --smoke:     tiny frames and one epoch, to check the pipeline in minutes (its own configuration name)
# A run whose (ensemble, row, seed) is already in runs.csv with the same configuration is skipped, so the
# table can be built up over several sittings; docs/native-table.md explains the design.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=runs/native; RESULTS=docs/results/native; ENSEMBLES="unsupervised supervised heterogeneous"
ROWS="none mean median random mondi_no_beta mondi mean_no_unsup"; SEEDS="1 2 3"; EPOCHS=10; TEACHER_EPOCHS=
SETUP=1; SMOKE=0
while (($#)); do
  case "$1" in
    --out) OUT="$2"; shift ;;
    --results) RESULTS="$2"; shift ;;
    --ensembles) ENSEMBLES="$2"; shift ;;
    --rows) ROWS="$2"; shift ;;
    --seeds) SEEDS="$2"; shift ;;
    --epochs) EPOCHS="$2"; shift ;;
    --teacher_epochs) TEACHER_EPOCHS="$2"; shift ;;
    --skip_setup) SETUP=0 ;;
    --smoke) SMOKE=1 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "native_table.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
for e in $ENSEMBLES; do
  [[ $e =~ ^(unsupervised|supervised|heterogeneous)$ ]] || { echo "native_table.sh: --ensembles: unknown '$e'" >&2; exit 2; }
done
source tools/table_rows.sh
check_table_args native_table.sh
DEFAULT_TEACHER_EPOCHS=$( ((SMOKE)) && echo 1 || echo 10 )
TEACHER_EPOCHS=${TEACHER_EPOCHS:-$DEFAULT_TEACHER_EPOCHS}
[[ $TEACHER_EPOCHS =~ ^[1-9][0-9]*$ ]] || { echo "native_table.sh: --teacher_epochs: '$TEACHER_EPOCHS' is not a positive integer" >&2; exit 2; }
if ((SETUP)); then tools/setup-deps.sh; tools/build.sh; fi
MONDI=build/mondi
PY=/usr/bin/python3

# Scale. 240 training triplets at batch 4 are 60 steps an epoch; the crop keeps the renders' pixel scale.
H=480; W=640; CROP_H=224; CROP_W=288; BATCH=4; N_TRAIN=240; N_VAL=16; N_TEST=40
POINTS=1500; TPOINTS=500   # the student sees 1500 points; every teacher the nested 500-point subset
if ((SMOKE)); then
  H=128; W=192; CROP_H=64; CROP_W=96; N_TRAIN=8; N_VAL=2; N_TEST=2; POINTS=120; TPOINTS=60; EPOCHS=1
fi
STEPS=$((EPOCHS * N_TRAIN / BATCH))
# The reference VOID schedule (5e-4 to epoch 15, 2e-4 to 20, 5e-5 to 50; selection from epoch 10), scaled
# from 50 epochs to $2 (default $EPOCHS).
scale() { local e=$(( ($1 * ${2:-$EPOCHS} + 25) / 50 )); ((e < 1)) && e=1; echo $e; }
WARMUP_EPOCH=$(( $(scale 10) + 1 ))
# A learned teacher's name, which says its epochs when they are not the default ones.
tname() { ((TEACHER_EPOCHS == DEFAULT_TEACHER_EPOCHS)) && echo "$1" || echo "$1-e$TEACHER_EPOCHS"; }
CONFIG="$( ((SMOKE)) && echo smoke || echo native)-${H}x${W}-crop${CROP_H}x${CROP_W}-b${BATCH}-n${N_TRAIN}-e${EPOCHS}-p${POINTS}-t${TPOINTS}"
((TEACHER_EPOCHS == DEFAULT_TEACHER_EPOCHS)) || CONFIG+="-te${TEACHER_EPOCHS}"
DATA=$OUT/data
mkdir -p "$OUT" "$RESULTS"
synth() {  # folder, seed, height, width, extra flags...
  local dir=$1 seed=$2 h=$3 w=$4; shift 4
  [[ -f $dir/.complete ]] && return 0
  echo "== synthetic data -> $dir"
  rm -rf "$dir"  # an unfinished earlier attempt
  $MONDI synth --output_path "$dir" --seed "$seed" --height "$h" --width "$w" --quiet "$@"
  touch "$dir/.complete"
}
# The target domain, and three shifted domains for the supervised teachers: other rooms seen through
# ten times fewer points, through noisy points, and through a camera of half the resolution.
synth "$DATA/target" 21 $H $W --n_train $N_TRAIN --n_val $N_VAL --n_test $N_TEST --n_points $TPOINTS $POINTS
needs_teachers() { [[ " $ENSEMBLES " == *" $1 "* ]] || [[ " $ENSEMBLES " == *" heterogeneous "* ]]; }
if needs_teachers supervised; then
  synth "$DATA/sparse" 22 $H $W --n_train $N_TRAIN --n_val 0 --n_test 0 --n_points $((POINTS / 10))
  synth "$DATA/noisy" 23 $H $W --n_train $N_TRAIN --n_val 0 --n_test 0 --n_points $POINTS --sparse_noise 0.05
  synth "$DATA/lowres" 24 $((H / 2)) $((W / 2)) --n_train $N_TRAIN --n_val 0 --n_test 0 --n_points $TPOINTS
fi
TR=$DATA/target/training/void/void_train; VA=$DATA/target/validation/void/void_val
TE=$DATA/target/testing/void/void_test

train_lists() {  # the training inputs of domain folder $1 at $2 points
  local t=$1/training/void/void_train
  echo --train_image0_path ${t}_image_$2.txt --train_sparse_depth0_path ${t}_sparse_depth_$2.txt \
    --train_intrinsics0_path ${t}_intrinsics_$2.txt --train_ground_truth0_path ${t}_ground_truth_$2.txt \
    --train_pose0_path ${t}_pose_$2.txt
}
VAL=(--val_image_path ${VA}_image_$POINTS.txt --val_sparse_depth_path ${VA}_sparse_depth_$POINTS.txt
  --val_intrinsics_path ${VA}_intrinsics_$POINTS.txt --val_ground_truth_path ${VA}_ground_truth_$POINTS.txt)
# Every run: the reference's pool sizes and optimiser schedule, given poses, validation every epoch.
common() {  # the flags of a run of $1 epochs
  local steps=$(($1 * N_TRAIN / BATCH))
  echo --n_height $CROP_H --n_width $CROP_W --n_batch $BATCH --learning_rates_depth 5e-4 2e-4 5e-5 \
    --learning_schedule_depth $(scale 15 $1) $(scale 20 $1) $1 --use_given_pose --max_steps $steps \
    --n_checkpoint $((N_TRAIN / BATCH)) --n_summary $steps --quiet
}
COMMON=($(common $EPOCHS))
# KBNet's unsupervised recipe, for the learned unsupervised teacher and the "none" row (with the MonDi
# scripts' w_sparse_depth = w_smoothness = 0 the photometric loss alone runs to the far depth bound).
UNSUP=(--w_structure 0.95 --w_sparse_depth 0.6 --w_smoothness 0.04)
# Ground truth as the only distillation target and no unsupervised term: plain supervised training.
SUPERVISED=(--ensemble_method single --ensemble_teacher 0 --w_color 0 --w_structure 0 --w_sparse_depth 0
  --w_smoothness 0)

learned_teacher() {  # name, then the training flags
  local name; name=$(tname "$1"); shift
  local dir=$OUT/teachers/$name
  [[ -f $dir/last.mondi ]] || $MONDI train $(common $TEACHER_EPOCHS) "${VAL[@]}" --seed 1 "$@" --checkpoint_path "$dir"
  for split in "$TR" "$TE"; do
    $MONDI teachers --checkpoint "$dir/last.mondi" --checkpoint_name "$name" --image_path ${split}_image_$TPOINTS.txt \
      --sparse_depth_path ${split}_sparse_depth_$TPOINTS.txt --intrinsics_path ${split}_intrinsics_$TPOINTS.txt \
      --output_path "$DATA/teacher_output_$(basename "$split")" --output_list_prefix ${split}_teacher_output_$POINTS \
      --skip_existing > /dev/null
  done
}
CLASSICAL=(nearest ip_basic_vio geodesic harmonic)
echo "== teachers (all from the $TPOINTS-point subset)"
for split in "$TR" "$TE"; do
  $MONDI teachers --method "${CLASSICAL[@]}" --image_path ${split}_image_$TPOINTS.txt \
    --sparse_depth_path ${split}_sparse_depth_$TPOINTS.txt --intrinsics_path ${split}_intrinsics_$TPOINTS.txt \
    --output_path "$DATA/teacher_output_$(basename "$split")" --output_list_prefix ${split}_teacher_output_$POINTS \
    --skip_existing > /dev/null
done
if needs_teachers unsupervised; then
  learned_teacher kbnet_unsup --model kbnet --ensemble_method none "${UNSUP[@]}" $(train_lists "$DATA/target" $POINTS)
fi
if needs_teachers supervised; then
  for d in sparse:$((POINTS / 10)) noisy:$POINTS lowres:$TPOINTS; do
    dom=${d%%:*}; p=${d##*:}; t=$DATA/$dom/training/void/void_train
    learned_teacher sup_$dom "${SUPERVISED[@]}" $(train_lists "$DATA/$dom" $p) --train_teacher_output0_paths ${t}_ground_truth_$p.txt
  done
fi
members() {
  case $1 in
    unsupervised) echo "${CLASSICAL[*]} $(tname kbnet_unsup)" ;;
    supervised) echo "$(tname sup_sparse) $(tname sup_noisy) $(tname sup_lowres)" ;;
    heterogeneous) echo "${CLASSICAL[*]} $(tname kbnet_unsup) $(tname sup_sparse) $(tname sup_noisy) $(tname sup_lowres)" ;;
  esac
}
STUDENT=($(train_lists "$DATA/target" $POINTS) "${COMMON[@]}" "${VAL[@]}" --epoch_pose_for_ensemble $WARMUP_EPOCH)
TEST=(--image_path ${TE}_image_$POINTS.txt --sparse_depth_path ${TE}_sparse_depth_$POINTS.txt
  --intrinsics_path ${TE}_intrinsics_$POINTS.txt)
GT_EVAL=(--range void --ground_truth_path ${TE}_ground_truth_$POINTS.txt)
COMMIT=$(git rev-parse --short=12 HEAD 2>/dev/null || echo unknown)
for ens in $ENSEMBLES; do
  TEACHERS=($(members "$ens")); TL=(); TEST_TL=(); MAPS=()
  for t in "${TEACHERS[@]}"; do
    TL+=("${TR}_teacher_output_$POINTS-$t.txt"); TEST_TL+=("${TE}_teacher_output_$POINTS-$t.txt")
    MAPS+=("$DATA/teacher_output_void_train/$t" "$DATA/teacher_output_void_test/$t")
  done
  run_rows "$ens" "$(teacher_hash "${MAPS[@]}")"
  for t in "${TEACHERS[@]}"; do record_teacher "$t" "${TE}_teacher_output_$POINTS-$t.txt"; done
done
$PY tools/native_table.py render --results "$RESULTS"
echo "table: $RESULTS/table.md"
