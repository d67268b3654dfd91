#pragma once
// Everything one training run is configured with, and the released code's settings per dataset.
// `mondi train` binds each of its flags to one field here (tools/cmd_train.cpp).
#include <cstdint>
#include <optional>
#include <string>

#include "model/depth_net.h"
#include "model/posenet.h"
#include "train/data/augment.h"
#include "train/data/dataset.h"
#include "train/ensemble.h"
#include "train/eval/metrics.h"
#include "train/losses.h"
#include "train/schedule.h"

namespace mondi::train {

struct TrainConfig {
  data::DatasetConfig train_data;
  std::optional<data::DatasetConfig> val_data;
  data::AugmentConfig augment;
  model::DepthNetConfig depth_net = model::DepthNetConfig::student();
  model::PoseNetConfig pose_net;

  bool monocular = true;     // temporal triplets (needs poses: PoseNet or given)
  bool stereo = false;       // stereo pairs with focal·baseline
  bool use_given_pose = false;  // true relative poses from the pose lists instead of PoseNet

  LossConfig loss;
  EnsembleConfig ensemble;
  int epoch_pose_for_ensemble = 10;  // temporal views enter selection from this (1-based) epoch

  int n_batch = 8;
  PiecewiseSchedule lr_depth{{5e-4, 2e-4, 5e-5}, {15, 20, 50}, "--learning_rates_depth"};
  PiecewiseSchedule lr_pose{{5e-4, 2e-4, 5e-5}, {15, 20, 50}, "--learning_rates_pose"};
  PiecewiseSchedule aug_prob{{1.0}, {-1}, "--augmentation_probabilities"};
  double weight_decay_depth = 0, weight_decay_pose = 0;
  double adam_beta1 = 0.9, adam_beta2 = 0.999;  // both nets' Adam (the reference: PyTorch's defaults)
  int64_t max_steps = -1;  // stop early (tests, quick runs); −1 = run the whole schedule

  std::string checkpoint_path;  // output folder (required)
  int n_checkpoint = 1000;
  int n_summary = 1000;         // image summaries (PNG) every n steps; 0 = never
  int n_log = 1;                // CSV row every n steps
  int64_t validation_start_step = 0;
  eval::EvalRange eval_range = eval::kVoidRange;
  std::string resume_path;      // a checkpoint written by this trainer
  std::string depth_model_restore_path;  // initial depth weights (any checkpoint with a depth net)
  uint64_t seed = 1;
  bool background_loader = true;
  bool quiet = false;

  // Data sanity before work starts: every training sample's sparse map must hold a point and every
  // teacher map a prediction. A bad sample is an error naming the file, or, with skip_bad_samples,
  // is dropped and counted.
  bool check_data = true;
  bool skip_bad_samples = false;
  // A step whose loss or any weight gradient is not finite: stop with the state of the last good
  // step (default), or skip that step's update and count it.
  bool skip_nonfinite_steps = false;
  // Keep concatenations and upsamplings stored from forward to backward instead of remaking them in
  // backward (faster by a copy pass, larger by their memory); results are identical either way.
  bool keep_activations = false;
  // Write op_profile.csv: every step's wall time by op and phase (engine/op_profile.h).
  bool profile = false;
};

// The released code's settings for a dataset and network: the dataset's pool sizes, depth range, crop,
// point-removal range, evaluation caps and alpha. paper_variants = true takes the paper's equations
// wherever the paper and the code differ (docs/reference-behaviour.md §Differences): alpha 0.1 for VOID,
// w_smoothness 0.1, the mean over views, 1 − SSIM for selection and for ℓ_st, the absolute k×k sparse
// deviation and ℓ_md over all pixels. It leaves the sparse overwrite and the warm-up as they are.
TrainConfig reference_train_config(model::Dataset dataset, bool kbnet, bool paper_variants);

}  // namespace mondi::train
