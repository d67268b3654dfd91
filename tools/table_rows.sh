# Sourced by tools/native_table.sh and tools/real_table.sh: the table's rows, each trained, tested on the
# held-out frames and recorded by tools/native_table.py. Both scripts set, before calling:
#   MONDI, PY, OUT, RESULTS, CONFIG, COMMIT, STEPS, SEEDS, ROWS, UNSUP (array: the unsupervised recipe),
#   STUDENT   (array) `mondi train` flags of every student: data, crop, schedule, validation
#   TEST      (array) `mondi eval` flags for a student on the test frames: image, sparse, K lists
#   GT_EVAL   (array) `mondi eval` flags of the test ground truth and the evaluation range
#   TEACHERS, TL, TEST_TL (arrays) the ensemble's names, training lists and test lists

check_table_args() {  # $1: the script's name for messages; checks ROWS, SEEDS and EPOCHS
  local r s
  for r in $ROWS; do
    [[ $r =~ ^(none|mean|median|random|mondi_no_beta|mondi|mean_no_unsup|mondi_full_unsup|mondi_monitored)$ ]] || { echo "$1: --rows: unknown '$r'" >&2; exit 2; }
  done
  for s in $SEEDS; do [[ $s =~ ^[0-9]+$ ]] || { echo "$1: --seeds: '$s' is not a seed" >&2; exit 2; }; done
  [[ $EPOCHS =~ ^[1-9][0-9]*$ ]] || { echo "$1: --epochs: '$EPOCHS' is not a positive integer" >&2; exit 2; }
}

row_flags() {  # the `mondi train` flags that make row $1
  case $1 in
    none) echo --ensemble_method none "${UNSUP[@]}" ;;
    mean_no_unsup) echo --ensemble_method mean --w_color 0 --w_structure 0 --w_sparse_depth 0 --w_smoothness 0 ;;
    # Not a row of the paper: ours with λ = 0, so Q = 1[d̄ > 0] and the unsupervised terms keep weight 1
    # everywhere, as in the mean row. It isolates selection from the loss's composition.
    mondi_full_unsup) echo --ensemble_method mondi --w_ensemble_temperature 0 ;;
    # Not a row of the paper: ours with a λ at which the monitor acts on the native table's data (mean Q
    # about 0.9; docs/native-table.md), and the warm-up's constant error scaled so that its Q stays 0.995.
    mondi_monitored) echo --ensemble_method mondi --w_ensemble_temperature 3e4 --ensemble_warmup_error 1.67e-7 ;;
    *) echo --ensemble_method "$1" ;;
  esac
}

# run_rows ENSEMBLE HASH: every (seed, row) of $SEEDS x $ROWS not yet in runs.csv. "none" does not use
# the ensemble, so it is run once per configuration, under the name "any". Each run has its own folder
# under $OUT/students/$CONFIG. The first "ours" run of an ensemble leaves its last training summary as
# $RESULTS/montage-ENSEMBLE.png and its test-frame montage (`mondi eval --montage`) as
# $RESULTS/montage-test-ENSEMBLE.png; later runs (other seeds, other configurations) do not replace them.
run_rows() {
  local ens=$1 hash=$2 seed row key dir
  for seed in $SEEDS; do
    for row in $ROWS; do
      key=$ens; [[ $row == none ]] && key=any
      $PY tools/native_table.py has --results "$RESULTS" --config "$CONFIG" --ensemble "$key" --row "$row" \
        --seed "$seed" && continue
      dir=$OUT/students/$CONFIG/$key/$row/seed$seed
      echo "== $key / $row / seed $seed: $STEPS steps -> $dir"
      rm -rf "$dir"
      $MONDI train "${STUDENT[@]}" $(row_flags "$row") --train_teacher_output0_paths "${TL[@]}" --seed "$seed" \
        --checkpoint_path "$dir"
      $MONDI eval --checkpoint "$dir/last.mondi" "${TEST[@]}" "${GT_EVAL[@]}" --teacher_paths "${TEST_TL[@]}" \
        --output_csv "$dir/test_metrics.csv" --congruence_csv "$dir/test_congruence.csv" \
        --montage "$dir/test_montage.png" --montage_frames 3 > "$dir/test_eval.txt"
      $PY tools/native_table.py record --results "$RESULTS" --config "$CONFIG" --ensemble "$key" --row "$row" \
        --seed "$seed" --commit "$COMMIT" --teacher_hash "$([[ $key == any ]] && echo - || echo "$hash")" \
        --teachers "${TEACHERS[@]}" --run "$dir"
      if [[ $row == mondi && ! -f $RESULTS/montage-$ens.png ]]; then
        cp "$dir/summaries/step$STEPS.png" "$RESULTS/montage-$ens.png"
      fi
      if [[ $row == mondi && ! -f $RESULTS/montage-test-$ens.png ]]; then
        cp "$dir/test_montage.png" "$RESULTS/montage-test-$ens.png"
      fi
    done
  done
}

# record_teacher NAME TEST_LIST: the teacher's own test metrics, once per configuration.
record_teacher() {
  local name=$1 list=$2 dir=$OUT/teacher_eval/$1
  $PY tools/native_table.py has --results "$RESULTS" --config "$CONFIG" --ensemble teacher --row "$name" --seed 0 \
    && return 0
  mkdir -p "$dir"
  $MONDI eval --prediction_path "$list" "${GT_EVAL[@]}" --output_csv "$dir/test_metrics.csv" > "$dir/test_eval.txt"
  $PY tools/native_table.py record --results "$RESULTS" --config "$CONFIG" --ensemble teacher --row "$name" --seed 0 \
    --commit "$COMMIT" --teacher_hash - --teachers "$name" --run "$dir"
}

# teacher_hash DIR...: one hash over every file under the given teacher-map folders, with the folder
# names but not their location, so the same maps rebuilt elsewhere hash the same.
teacher_hash() {
  local d
  for d in "$@"; do
    (cd "$d/.." && find "$(basename "$d")" -type f -print0 | sort -z | xargs -0 sha256sum)
  done | sha256sum | cut -c1-16
}
