#pragma once
// `mondi train`: the student (or KBNet) and, for monocular supervision, PoseNet, trained jointly
// with two Adam optimisers. One step reads top to bottom in Trainer::train_step:
//   load batch → augment (loader thread) → student forward → poses → reconstructions →
//   teacher residuals and selection (no grad) → monitor → losses → backward → optimiser steps → log.
// Checkpoints hold everything needed to resume bit-exactly (both networks, both optimisers, the step;
// data order and all randomness are pure functions of (seed, step)).
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/adam.h"
#include "engine/file_writer.h"
#include "engine/sample_tree.h"
#include "train/eval/evaluate_model.h"
#include "model/depth_net.h"
#include "model/posenet.h"
#include "train/data/augment.h"
#include "train/data/batch_loader.h"
#include "train/data/dataset.h"
#include "train/ensemble.h"
#include "train/eval/metrics.h"
#include "train/losses.h"
#include "train/schedule.h"
#include "train/train_config.h"

namespace mondi::train {

struct StepStats {
  int64_t step = 0;
  int epoch = 0;
  LossTerms loss;
  double mean_q = 0, lr_depth = 0, lr_pose = 0, step_seconds = 0, wait_seconds = 0;
  std::vector<double> win_fraction;
  bool warmup = false;
  std::string nonfinite;  // what was not finite ("" = the step was applied)
  // Fractions of the student's predicted pixels within 1% of the depth bounds m and M (a pile-up at M
  // is how a student learns "far" from far returns or textureless surfaces), and of targets capped.
  double at_min_depth = 0, at_max_depth = 0, capped_targets = 0;
  // This process's memory after the step, in MiB: the most tensor bytes live at once during it, the
  // bytes the tensor pool holds (live + cached for reuse), and the resident set the system reports.
  double mem_peak_live_mib = 0, mem_pool_mib = 0, mem_rss_mib = 0;
  // PoseNet against the true relative poses, when the training lists have them (--train_pose0_path
  // without --use_given_pose), over both temporal views of the batch: mean ‖t̂ − t‖ in metres, the
  // ratio Σ‖t̂‖ / Σ‖t‖ (the scale PoseNet has learned; 1 is right) and the mean rotation error
  // angle(R̂ᵀR) in degrees. NaN when not measured.
  double pose_t_err_m = std::nan(""), pose_t_ratio = std::nan(""), pose_r_err_deg = std::nan("");
};

struct ValidationResult {
  int64_t step = 0;
  eval::MetricSummary summary;
  eval::MetricSummary input;  // against the validation frames' own sparse points (the input fit)
};

class Trainer {
 public:
  explicit Trainer(TrainConfig cfg);
  ~Trainer();
  // Runs until the schedule (or max_steps) ends; returns the final validation (if any).
  std::optional<ValidationResult> run();

  model::DepthNet& depth_net() { return *depth_; }
  model::PoseNet* pose_net() { return pose_.get(); }
  int64_t step() const { return step_; }
  const TrainConfig& config() const { return cfg_; }

  void save_checkpoint(const std::string& path) const;
  // Full state (resume) or, with weights_only, just the depth network's weights.
  void load_checkpoint(const std::string& path, bool weights_only = false);
  ValidationResult validate();

 private:
  StepStats train_step(const data::Batch& b, int epoch);
  void write_summary(const data::Batch& b, const Var& depth, const EnsembleResult& ens);
  void log_row(const StepStats& s);
  // train_log.csv has the pose_* columns: PoseNet runs and the training lists carry true poses.
  bool logs_pose_error() const { return pose_ && train_ds_->has_pose(); }
  // Appends the op profile of the step just run (engine/op_profile.h) to op_profile.csv.
  void log_profile(const StepStats& s);

  TrainConfig cfg_;
  std::unique_ptr<data::Dataset> train_ds_, val_ds_;
  std::unique_ptr<model::DepthNet> depth_;
  std::unique_ptr<model::PoseNet> pose_;
  std::unique_ptr<Adam> opt_depth_, opt_pose_;
  int64_t step_ = 0;
  bool root_ = true;  // rank 0 (or the only process): the one that writes files
  std::unique_ptr<TreeSum<float>> grad_sum_;  // the student's gradient over a batch's samples
  std::vector<int64_t> wins_;  // selection statistics since the last checkpoint
  // Pixels won per (distilled-depth bin, teacher) over the whole run (the paper's Fig. 3).
  static constexpr int kDepthBins = 16;
  std::vector<int64_t> depth_bin_wins_;
  void write_selection_stats() const;
  std::optional<eval::DepthMetrics> best_;
  LogFile csv_;
  LogFile profile_log_;  // op_profile.csv, with --profile
  int64_t skipped_steps_ = 0;
  int64_t poison_step_ = -1;
  double pile_sum_ = 0;      // Σ (at_min_depth + at_max_depth) since the last checkpoint
  int64_t pile_steps_ = 0;
  std::string last_checkpoint_;  // the newest periodic checkpoint written by this run ("" = none yet)
  void check_training_data();
};

}  // namespace mondi::train
