#!/usr/bin/env bash
# Whole-step timing at the reference size: one `mondi train` step = student + PoseNet forward, seven
# teachers' selection with both temporal warps (--epoch_pose_for_ensemble 1), every loss, backward and
# both Adam steps, on a 448x576 crop of synthetic 480x640 VOID-style triplets. The four classical teachers
# are listed twice (and nearest a third time) to make seven, which costs the same as seven distinct ones.
# Prints the time of every step (the first one includes touching fresh memory) and the peak RSS.
#
# Usage: bench/time_train_step.sh [--batch N] [--steps N] [--ranks N] [--build DIR] [--work DIR] [--perf]
#                                 [--profile] [--peak_gflops P] [--extra "ARGS"]
#   defaults: --batch 1 --steps 4 --ranks 1 --build build --work /tmp/mondi_step_bench (data is reused)
#   --profile runs `mondi train --profile` and prints steps 2..N by op class (bench/op_profile_table.py;
#   --peak_gflops: the FMA peak of the cores used, from bench_conv, to show the convolutions' share of it).
#   --extra passes ARGS on to `mondi train` (e.g. --extra --keep_activations).
#   --ranks N runs `mpirun -np N` (OMP_NUM_THREADS threads each; peak RSS is then the largest rank's).
#   --perf attaches `perf record -g` once step 1 is logged and prints steps 2..N by op class
#   (bench/profile_step.py; build with -fno-omit-frame-pointer for whole call chains).
set -euo pipefail
cd "$(dirname "$0")/.."
BATCH=1; STEPS=4; RANKS=1; BUILD=build; WORK=/tmp/mondi_step_bench; PERF=0; PROFILE=0; PEAK=0; EXTRA=
while (($#)); do
  case "$1" in
    --batch) BATCH="$2"; shift ;;
    --steps) STEPS="$2"; shift ;;
    --ranks) RANKS="$2"; shift ;;
    --build) BUILD="$2"; shift ;;
    --work) WORK="$2"; shift ;;
    --perf) PERF=1 ;;
    --profile) PROFILE=1 ;;
    --peak_gflops) PEAK="$2"; shift ;;
    --extra) EXTRA="$2"; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "time_train_step.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
MONDI=$BUILD/mondi
[[ -x $MONDI ]] || { echo "time_train_step.sh: $MONDI not found; build first (tools/build.sh)" >&2; exit 2; }
DATA=$WORK/data
TR=$DATA/training/void/void_train
N_TRAIN=$((BATCH > 8 ? BATCH : 8))
if [[ ! -f $DATA/.complete_$N_TRAIN ]]; then
  rm -rf "$DATA"
  $MONDI synth --output_path "$DATA" --seed 21 --n_train $N_TRAIN --n_val 0 --n_test 0 --height 480 --width 640 \
    --n_points 750 1500 --samples_per_sequence 8 --quiet
  $MONDI teachers --method nearest ip_basic_vio geodesic harmonic --image_path ${TR}_image_750.txt \
    --sparse_depth_path ${TR}_sparse_depth_750.txt --intrinsics_path ${TR}_intrinsics_750.txt \
    --output_path "$DATA/teachers" --output_list_prefix ${TR}_teacher_output
  touch "$DATA/.complete_$N_TRAIN"
fi
T=(); for t in nearest ip_basic_vio geodesic harmonic nearest ip_basic_vio geodesic; do T+=("${TR}_teacher_output-$t.txt"); done
RUN=$WORK/run_b$BATCH
rm -rf "$RUN"
LAUNCH=()
if ((RANKS > 1)); then
  LAUNCH=(mpirun --allow-run-as-root --oversubscribe -np "$RANKS" -x OMP_NUM_THREADS)
fi
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
TRAIN=($MONDI train --train_image0_path ${TR}_image_1500.txt --train_sparse_depth0_path ${TR}_sparse_depth_1500.txt
  --train_intrinsics0_path ${TR}_intrinsics_1500.txt --train_teacher_output0_paths "${T[@]}"
  --n_batch $BATCH --n_height 448 --n_width 576 --epoch_pose_for_ensemble 1 --max_steps $STEPS
  --n_checkpoint 0 --n_summary 0 --quiet --checkpoint_path "$RUN")
read -r -a EXTRA_ARGS <<< "$EXTRA"
TRAIN+=("${EXTRA_ARGS[@]}")
((PROFILE)) && TRAIN+=(--profile)
if ((PERF)); then
  ((RANKS == 1 && STEPS >= 2)) || { echo "time_train_step.sh: --perf needs one rank and --steps >= 2" >&2; exit 2; }
  FREQ=199
  /usr/bin/time -f "%e s wall, %U s user, %S s sys, peak RSS %M KiB" -o "$WORK/time_b$BATCH.txt" "${TRAIN[@]}" &
  PID=$!
  until [[ -f $RUN/train_log.csv && $(wc -l < "$RUN/train_log.csv") -ge 2 ]]; do
    kill -0 $PID 2>/dev/null || break
    sleep 0.2
  done
  MPID=$(pgrep -P $PID -x mondi || echo $PID)
  perf record -q -F $FREQ -g -p "$MPID" -o "$WORK/perf_b$BATCH.data" 2>/dev/null || true
  wait $PID
else
  /usr/bin/time -f "%e s wall, %U s user, %S s sys, peak RSS %M KiB" -o "$WORK/time_b$BATCH.txt" \
    "${LAUNCH[@]}" "${TRAIN[@]}"
fi
echo "batch $BATCH at 448x576, 7 teachers, student + PoseNet ($(nproc) cores, $RANKS rank(s) x OMP_NUM_THREADS=$OMP_NUM_THREADS)"
awk -F, 'NR > 1 { printf "step %d: %.2f s\n", $1, $13 }' "$RUN/train_log.csv"
cat "$WORK/time_b$BATCH.txt"
if ((PROFILE && STEPS >= 2)); then
  echo "op profile of steps 2..$STEPS (wall time):"
  bench/op_profile_table.py "$RUN/op_profile.csv" --from_step 2 --peak_gflops "$PEAK"
fi
if ((PERF)); then
  echo "profile of steps 2..$STEPS by op class:"
  perf script -i "$WORK/perf_b$BATCH.data" 2>/dev/null | bench/profile_step.py --frequency $FREQ --steps $((STEPS - 1))
fi
