// mondi train: monitored distillation (and its baselines) on the CPU. Flag names follow the
// reference's train_mondi.py wherever the concept is the same.
#include <omp.h>

#include <array>
#include <cstdio>
#include <stdexcept>

#include "engine/process_group.h"
#include "tools/command.h"
#include "tools/flags.h"
#include "train/trainer.h"

using namespace mondi;

namespace {

// More OpenMP threads than any one machine has cores gains nothing and can exhaust the runtime.
constexpr int kMaxThreads = 1024;

const char* kDescription =
    "Trains the Monitored Distillation student (or KBNet) from a blind ensemble of teachers.\n"
    "\n"
    "Defaults reproduce the released code (see docs/reference-behaviour.md), because that code produced\n"
    "the published numbers: alpha 1.0, w_smoothness 0, the residual sum_ch clamp((1-SSIM)/2) for\n"
    "selection (per-pixel MIN over views) and for l_st, relative sparse deviation on the 3x3 min-dilated map,\n"
    "l_md normalised by sum Q per image, the 0.3 m sparse overwrite for the selecting methods only (mondi,\n"
    "mondi_no_beta; --ensemble_overwrite_all_methods extends it to the baselines), and temporal views in\n"
    "selection from epoch 10 (--epoch_pose_for_ensemble; before it one random teacher per batch). These\n"
    "two hold with --use_given_pose too: given poses and the warm-up are separate choices.\n"
    "--paper_variants switches exactly these to the paper's equations: alpha 0.1 for VOID, w_smoothness\n"
    "0.1, mean over views, 1-SSIM for selection (--ensemble_residual) and for l_st (--structure_score),\n"
    "absolute k x k sparse deviation, l_md over all pixels. It changes neither the overwrite nor the\n"
    "warm-up. Two reference defects are corrected by default and available as flags:\n"
    "--reference_intrinsics_bug (KB3 and KB4 use half-resolution K) and --stale_validity (validity map\n"
    "not updated after point removal).\n"
    "\n"
    "Outputs in --checkpoint_path: train_log.csv (every loss term, mean Q, teacher win fractions, learning\n"
    "rates, timing, skipped = 1 for a step whose update was skipped, the fractions of predicted pixels at the\n"
    "depth bounds and of capped targets), validation.csv, checkpoint-<step>.mondi,\n"
    "last.mondi, best.mondi, summaries/step<N>/*.png. Every file is replaced atomically; --resume trims both\n"
    "logs to the resumed step, so replayed steps are never logged twice; a fresh run starts fresh logs.\n"
    "\n"
    "Under mpirun -np P (docs/distributed.md) each process trains on its slice of every batch (--n_batch\n"
    "stays the global batch) and rank 0 writes the outputs; the checkpoint has the same bytes for any P.";

std::vector<int> shifted(const std::vector<int>& v, int by) {
  std::vector<int> o;
  for (int x : v) o.push_back(x + by);
  return o;
}

// A setting with the released code's variant and the paper's, named on the command line.
bool paper_chosen(const std::string& v, const char* flag, const char* code, const char* paper) {
  if (v == code) return false;
  if (v == paper) return true;
  throw std::invalid_argument(std::string(flag) + ": expected " + code + " or " + paper + ", got '" + v + "'");
}

// An augmentation range flag: LO HI, or -1 for off.
std::vector<double> range_flag(bool on, const std::array<double, 2>& r) {
  return on ? std::vector<double>{r[0], r[1]} : std::vector<double>{-1};
}
void set_range(const std::vector<double>& v, const char* flag, bool& on, std::array<double, 2>& r) {
  if (v.size() == 1 && v[0] < 0) {
    on = false;
    return;
  }
  if (v.size() != 2 || v[0] > v[1]) throw std::invalid_argument(std::string(flag) + ": expected two values LO HI, or -1");
  on = true;
  r = {v[0], v[1]};
}

// Flag values that are not a field of TrainConfig as they stand: they are converted once parsing is done.
struct Unbound {
  std::string dataset, model;
  bool paper_variants = false;
  data::StreamLists right;  // KITTI right camera: used when its image list is given
  data::DatasetConfig val;
  std::vector<int> backprojection_levels;  // 0-based on the command line
  std::vector<std::string> supervision;
  std::vector<double> lr_depth, lr_pose, aug_probs, adam_betas;
  std::vector<int> sched_depth, sched_pose, aug_sched;
  std::vector<double> remove_points, brightness, contrast, saturation;
  bool no_augmentation = false;
  std::string activation, ensemble_method, distill_loss, view_combine, ensemble_residual, structure_score,
      sparse_deviation, distill_normalization;
  int validation_start_step = 0, seed = 1, max_steps = -1, threads = 0;
};

void add_data_flags(cli::Flags& f, train::TrainConfig& c, Unbound& u) {
  data::StreamLists& s0 = c.train_data.stream0;
  data::StreamLists& s1 = u.right;
  f.add_string("--train_image0_path", "list of training image triplets [t-d | t | t+d] (left camera)", &s0.image, "", true);
  f.add_string("--train_image1_path", "list of right-camera triplets (stereo, KITTI)", &s1.image, "");
  f.add_string("--train_sparse_depth0_path", "list of sparse depth PNGs (uint16, m*256)", &s0.sparse_depth, "", true);
  f.add_string("--train_sparse_depth1_path", "right-camera sparse depth list", &s1.sparse_depth, "");
  f.add_string("--train_ground_truth0_path", "ground-truth list (used only for summaries, never for training)",
               &s0.ground_truth, "");
  f.add_string("--train_ground_truth1_path", "right-camera ground-truth list", &s1.ground_truth, "");
  f.add_strings("--train_teacher_output0_paths", "one list of teacher depth PNGs per teacher (ensemble order)",
                &s0.teachers, {});
  f.add_strings("--train_teacher_output1_paths", "right-camera teacher lists", &s1.teachers, {});
  f.add_string("--train_intrinsics0_path", "list of K files (.npy or 3x3 text)", &s0.intrinsics, "", true);
  f.add_string("--train_intrinsics1_path", "right-camera K list", &s1.intrinsics, "");
  f.add_string("--train_focal_length_baseline0_path", "list of [f, B] .npy files (stereo)", &s0.focal_length_baseline, "");
  f.add_string("--train_focal_length_baseline1_path", "right-camera [f, B] list", &s1.focal_length_baseline, "");
  f.add_string("--train_pose0_path", "list of true relative-pose files (synthetic data, for --use_given_pose)", &s0.pose, "");
  f.add_string("--root", data::kRootFlagHelp, &c.train_data.root, "");
  f.add_string("--data_root", "the same as --root (its earlier name)", &c.train_data.root, "");
  f.add_string("--val_image_path", "validation image list (single frames)", &u.val.stream0.image, "");
  f.add_string("--val_sparse_depth_path", "validation sparse depth list", &u.val.stream0.sparse_depth, "");
  f.add_string("--val_intrinsics_path", "validation K list", &u.val.stream0.intrinsics, "");
  f.add_string("--val_ground_truth_path", "validation ground-truth list", &u.val.stream0.ground_truth, "");
}

void add_model_flags(cli::Flags& f, train::TrainConfig& c, Unbound& u) {
  model::DepthNetConfig& d = c.depth_net;
  f.add_string("--dataset", "void or kitti: the defaults of pool sizes, depth range, crop, removal range, eval caps "
               "and alpha (--help after --dataset shows them)", &u.dataset, u.dataset);
  f.add_string("--model", "student (5.3 M) or kbnet (6.96 M)", &u.model, u.model);
  f.add_int("--n_batch", "samples per batch", &c.n_batch, c.n_batch, cli::between(1, 4096));
  f.add_int("--n_height", "training crop height", &c.augment.crop_height, c.augment.crop_height, cli::between(32, 16384));
  f.add_int("--n_width", "training crop width", &c.augment.crop_width, c.augment.crop_width, cli::between(32, 16384));
  f.add_ints("--min_pool_sizes_sparse_to_dense_pool", "min-pool sizes", &d.min_pool_sizes, d.min_pool_sizes,
             cli::between(1, 1025));
  f.add_ints("--max_pool_sizes_sparse_to_dense_pool", "max-pool sizes", &d.max_pool_sizes, d.max_pool_sizes,
             cli::between(1, 1025));
  f.add_ints("--n_filters_encoder_image", "image (and fused) filters per encoder level", &d.image_filters,
             d.image_filters, cli::between(1, 4096));
  f.add_ints("--n_filters_encoder_depth", "depth filters per encoder level", &d.depth_filters, d.depth_filters,
             cli::between(1, 4096));
  f.add_ints("--n_convolutions_encoder", "convolutions per encoder level", &d.convs_per_level, d.convs_per_level,
             cli::between(1, 64));
  f.add_ints("--resolutions_backprojection", "0-based levels with calibrated backprojection", &u.backprojection_levels,
             shifted(d.backprojection_levels, -1), cli::between(0, 16));
  f.add_ints("--resolutions_depthwise_separable_encoder", "1-based levels with depthwise-separable convs",
             &d.depthwise_separable_levels, d.depthwise_separable_levels, cli::between(1, 16));
  f.add_ints("--n_filters_decoder", "decoder filters", &d.decoder_filters, d.decoder_filters, cli::between(1, 4096));
  f.add_double("--min_predict_depth", "m of depth = m/(sigmoid(o)+m/M)", &d.min_depth, d.min_depth, cli::above(0, 1e4));
  f.add_double("--max_predict_depth", "M", &d.max_depth, d.max_depth, cli::above(0, 1e4));
  f.add_string("--weight_initializer", "xavier_normal or kaiming_normal", &d.initializer, d.initializer);
  f.add_string("--activation_func", "leaky_relu or relu", &u.activation, "leaky_relu");
  f.add_bool("--reference_intrinsics_bug", "reproduce the reference's half-resolution K at KB3 and KB4 (the 1/4 and 1/8 grids)",
             &d.reference_intrinsics_bug, false);
}

void add_schedule_flags(cli::Flags& f, train::TrainConfig& c, Unbound& u) {
  f.add_strings("--supervision_types", "monocular and/or stereo", &u.supervision, {"monocular"});
  f.add_bool("--use_given_pose", "use the true relative poses (--train_pose0_path) instead of PoseNet",
             &c.use_given_pose, false);
  f.add_doubles("--learning_rates_depth", "piecewise learning rates of the depth net", &u.lr_depth, {5e-4, 2e-4, 5e-5},
                cli::above(0, 1));
  f.add_ints("--learning_schedule_depth", "1-based epochs after which the next rate starts", &u.sched_depth,
             {15, 20, 50}, cli::between(1, 1e6));
  f.add_doubles("--learning_rates_pose", "pose net rates (default: the depth net's)", &u.lr_pose, {}, cli::above(0, 1));
  f.add_ints("--learning_schedule_pose", "pose net schedule (default: the depth net's)", &u.sched_pose, {},
             cli::between(1, 1e6));
  f.add_double("--w_weight_decay_depth", "Adam weight decay of the depth net", &c.weight_decay_depth, 0, cli::between(0, 1));
  f.add_double("--w_weight_decay_pose", "Adam weight decay of the pose net", &c.weight_decay_pose, 0, cli::between(0, 1));
  f.add_doubles("--adam_betas", "Adam's beta1 beta2, both nets (the reference: PyTorch's defaults)", &u.adam_betas,
                {c.adam_beta1, c.adam_beta2}, cli::between(0, 0.999999));
}

void add_augmentation_flags(cli::Flags& f, train::TrainConfig& c, Unbound& u) {
  data::AugmentConfig& a = c.augment;
  f.add_doubles("--augmentation_probabilities", "augmentation gate probabilities", &u.aug_probs, {1.0}, cli::between(0, 1));
  f.add_ints("--augmentation_schedule", "epochs for the probabilities (-1 = never switch)", &u.aug_sched, {-1},
             cli::between(1, 1e6).or_value(-1));
  f.add_bool("--augmentation_random_swap",
             "KITTI left/right swap with horizontal flip (default: on for --dataset kitti with both cameras' lists, "
             "as the reference KITTI script; --no_augmentation_random_swap turns it off)", &a.random_swap, false);
  f.add_bool("--mirror_cx_on_swap", "mirror cx on the swap flip (the reference does not)", &a.mirror_cx, false);
  f.add_doubles("--augmentation_random_remove_points", "removal fraction range LO HI (-1 disables)", &u.remove_points,
                range_flag(a.remove_points, a.remove_range), cli::between(0, 1).or_value(-1));
  f.add_doubles("--augmentation_random_brightness", "brightness range LO HI (-1 disables)", &u.brightness,
                range_flag(a.brightness, a.brightness_range), cli::above(0, 10).or_value(-1));
  f.add_doubles("--augmentation_random_contrast", "contrast range LO HI (-1 disables)", &u.contrast,
                range_flag(a.contrast, a.contrast_range), cli::above(0, 10).or_value(-1));
  f.add_doubles("--augmentation_random_saturation", "saturation range LO HI (-1 disables)", &u.saturation,
                range_flag(a.saturation, a.saturation_range), cli::between(0, 10).or_value(-1));
  f.add_bool("--stale_validity", "keep the pre-removal validity map (reference behaviour)", &a.stale_validity, false);
  f.add_bool("--no_augmentation", "disable every augmentation except the crop", &u.no_augmentation, false);
}

void add_objective_flags(cli::Flags& f, train::TrainConfig& c, Unbound& u) {
  train::LossConfig& l = c.loss;
  train::EnsembleConfig& e = c.ensemble;
  using kernels::SsimScore;
  f.add_double("--w_stereo", "weight of stereo reconstruction terms", &l.w_stereo, l.w_stereo, cli::between(0, 1e6));
  f.add_double("--w_monocular", "weight of temporal reconstruction terms", &l.w_monocular, l.w_monocular, cli::between(0, 1e6));
  f.add_double("--w_color", "w_co, colour consistency", &l.w_color, l.w_color, cli::between(0, 1e6));
  f.add_double("--w_structure", "w_st, structural consistency", &l.w_structure, l.w_structure, cli::between(0, 1e6));
  f.add_double("--w_sparse_depth", "w_sz, sparse depth consistency", &l.w_sparse_depth, l.w_sparse_depth, cli::between(0, 1e6));
  f.add_double("--w_ensemble_depth", "w_md, distillation", &l.w_ensemble_depth, l.w_ensemble_depth, cli::between(0, 1e6));
  f.add_double("--w_ensemble_temperature", "lambda of the monitor Q = exp(-lambda E)", &e.lambda, e.lambda, cli::between(0, 1e6));
  f.add_double("--ensemble_warmup_error",
               "E of every pixel during the warm-up, so Q = exp(-lambda E) there (the reference: 0.05; with a larger "
               "lambda, 0.005/lambda keeps its warm-up Q of 0.995)",
               &e.warmup_error, e.warmup_error, cli::between(0, 1e6));
  f.add_double("--w_sparse_select_ensemble", "alpha of beta = 1 - exp(-alpha Z) (code: VOID 1.0, KITTI 0.001; paper VOID 0.1)",
               &e.alpha, e.alpha, cli::between(0, 1e6));
  f.add_int("--sparse_select_dilate_kernel_size", "k of the sparse min-dilation", &e.dilate_kernel, e.dilate_kernel,
            cli::between(1, 101));
  f.add_double("--w_smoothness", "w_sm (code 0, paper 0.1)", &l.w_smoothness, l.w_smoothness, cli::between(0, 1e6));
  f.add_string("--loss_func_ensemble_depth", "l1, l2 or smoothl1", &u.distill_loss, "l1");
  f.add_int("--epoch_pose_for_ensemble", "1-based epoch from which temporal views enter teacher selection (1 = no warm-up)",
            &c.epoch_pose_for_ensemble, c.epoch_pose_for_ensemble, cli::between(0, 1e6));
  f.add_string("--ensemble_method", "mondi, mondi_no_beta, mean, median, random, single, none", &u.ensemble_method, "mondi");
  f.add_int("--ensemble_teacher", "teacher index for --ensemble_method single", &e.single_teacher, 0, cli::between(0, 1023));
  f.add_double("--ensemble_overwrite_delta", "sparse overwrite threshold in metres (0 disables)", &e.overwrite_delta,
               e.overwrite_delta, cli::between(0, 1e3));
  f.add_bool("--ensemble_overwrite_all_methods",
             "apply the sparse overwrite to mean, median, random and single too (the released code: mondi only)",
             &e.overwrite_all_methods, false);
  f.add_double("--max_target_depth",
               "valid range of distillation targets in metres: pixels whose distilled depth exceeds it leave l_md "
               "and go to the unsupervised terms (0 = no cap, as the reference; e.g. a depth camera's range)",
               &e.max_target_depth, 0, cli::above(0, 1e4).or_value(0));
  u.view_combine = e.combine == train::ViewCombine::Mean ? "mean" : "min";
  u.ensemble_residual = e.score == SsimScore::PaperOneMinusMean ? "paper" : "reference";
  u.structure_score = l.score == SsimScore::PaperOneMinusMean ? "paper" : "reference";
  u.sparse_deviation = e.deviation == train::SparseDeviation::AbsoluteWindow ? "absolute_window" : "relative_dilated";
  u.distill_normalization = l.norm == train::DistillNorm::AllPixels ? "all_pixels" : "per_image_sum_q";
  f.add_string("--ensemble_view_combine", "min (code) or mean (paper) over views", &u.view_combine, u.view_combine);
  f.add_string("--ensemble_residual", "selection residual: reference (sum clamp((1-SSIM)/2)) or paper (1-SSIM)",
               &u.ensemble_residual, u.ensemble_residual);
  f.add_string("--structure_score", "l_st residual: reference (sum clamp((1-SSIM)/2)) or paper (1-SSIM)",
               &u.structure_score, u.structure_score);
  f.add_string("--ensemble_sparse_deviation", "relative_dilated (code) or absolute_window (paper)", &u.sparse_deviation,
               u.sparse_deviation);
  f.add_string("--distill_normalization", "per_image_sum_q (code) or all_pixels (paper)", &u.distill_normalization,
               u.distill_normalization);
  f.add_bool("--paper_variants", "the paper's equations wherever paper and code disagree (the defaults of alpha, "
             "w_smoothness and the five flags above; --help after it shows them)", &u.paper_variants, u.paper_variants);
}

void add_run_flags(cli::Flags& f, train::TrainConfig& c, Unbound& u) {
  f.add_double("--min_evaluate_depth", "evaluation lower cap", &c.eval_range.min_depth, c.eval_range.min_depth,
               cli::between(0, 1e4));
  f.add_double("--max_evaluate_depth", "evaluation upper cap", &c.eval_range.max_depth, c.eval_range.max_depth,
               cli::above(0, 1e4));
  f.add_string("--checkpoint_path", "output folder", &c.checkpoint_path, "", true);
  f.add_int("--n_checkpoint", "steps between checkpoints (and validations)", &c.n_checkpoint, c.n_checkpoint,
            cli::between(0, cli::kIntMax));
  f.add_int("--n_summary", "steps between PNG summaries (0 = never)", &c.n_summary, c.n_summary, cli::between(0, cli::kIntMax));
  f.add_int("--validation_start_step", "first step that validates", &u.validation_start_step, 0, cli::between(0, cli::kIntMax));
  f.add_string("--resume", "continue bit-exactly from a checkpoint of this trainer", &c.resume_path, "");
  f.add_string("--depth_model_restore_path", "initialise the depth net from a checkpoint", &c.depth_model_restore_path, "");
  f.add_int("--seed", "seed of every random draw (init, data order, augmentation, teacher draws)", &u.seed, 1,
            cli::between(0, cli::kIntMax));
  f.add_int("--max_steps", "stop after this many steps (-1 = the whole schedule)", &u.max_steps, -1,
            cli::between(0, cli::kIntMax).or_value(-1));
  f.add_int("--n_thread", "OpenMP threads (0 = OMP_NUM_THREADS or all cores; results do not depend on it)", &u.threads, 0,
            cli::between(0, kMaxThreads));
  f.add_bool("--quiet", "no progress output", &c.quiet, false);
  f.add_bool("--background_loader", "load batches on a second thread (--no_background_loader: on the training thread)",
             &c.background_loader, true);
  f.add_bool("--skip_bad_samples",
             "drop (and count) training samples whose sparse map has no point or a teacher map is all zero; "
             "without it such a sample is an error naming the file", &c.skip_bad_samples, false);
  f.add_bool("--data_check", "scan sparse and teacher maps at start-up (--no_data_check skips the scan)", &c.check_data, true);
  f.add_bool("--skip_nonfinite_steps",
             "skip (and count) the update of a step whose loss or gradient is not finite; without it the run stops "
             "and saves the state of the last good step", &c.skip_nonfinite_steps, false);
  f.add_bool("--keep_activations",
             "store concatenations and upsamplings from forward to backward instead of remaking them in backward: "
             "about 3% faster, 235 MiB more at batch 1, 448x576; results are bit-identical", &c.keep_activations, false);
  f.add_bool("--profile",
             "write op_profile.csv in --checkpoint_path: each step's wall time by op (and FLOPs of the convolutions), "
             "forward and backward apart, convolutions split by layer shape; results are bit-identical", &c.profile, false);
}

// The settings that need the whole command line: enums by name, schedules, ranges, and defaults that
// depend on other flags.
void finish_config(const cli::Flags& f, train::TrainConfig& c, const Unbound& u) {
  using kernels::SsimScore;
  model::DepthNetConfig& d = c.depth_net;
  if (f.was_set("--n_filters_encoder_image")) d.fused_filters = d.image_filters;
  if (f.was_set("--resolutions_backprojection")) d.backprojection_levels = shifted(u.backprojection_levels, 1);
  d.activation = model::parse_activation(u.activation);
  if (!u.right.image.empty()) c.train_data.stream1 = u.right;
  if (!u.val.stream0.image.empty()) {
    c.val_data = u.val;
    c.val_data->root = c.train_data.root;
    c.val_data->triplets = false;
  }

  c.monocular = c.stereo = false;
  for (auto& s : u.supervision) {
    if (s == "monocular") c.monocular = true;
    else if (s == "stereo") c.stereo = true;
    else throw mondi::cli::UsageError("--supervision_types: unknown type '" + s + "' (monocular, stereo)");
  }
  c.lr_depth = train::PiecewiseSchedule(u.lr_depth, u.sched_depth, "--learning_rates_depth/--learning_schedule_depth");
  c.lr_pose = u.lr_pose.empty()
                  ? c.lr_depth
                  : train::PiecewiseSchedule(u.lr_pose, u.sched_pose.empty() ? u.sched_depth : u.sched_pose,
                                             "--learning_rates_pose/--learning_schedule_pose");
  c.aug_prob = train::PiecewiseSchedule(u.aug_probs, u.aug_sched, "--augmentation_probabilities/--augmentation_schedule");
  if (u.adam_betas.size() != 2)
    throw mondi::cli::UsageError("--adam_betas: expected two values BETA1 BETA2, got " + std::to_string(u.adam_betas.size()));
  c.adam_beta1 = u.adam_betas[0], c.adam_beta2 = u.adam_betas[1];

  data::AugmentConfig& a = c.augment;
  if (!f.was_set("--augmentation_random_swap")) a.random_swap = u.dataset == "kitti" && c.train_data.stream1.has_value();
  set_range(u.remove_points, "--augmentation_random_remove_points", a.remove_points, a.remove_range);
  set_range(u.brightness, "--augmentation_random_brightness", a.brightness, a.brightness_range);
  set_range(u.contrast, "--augmentation_random_contrast", a.contrast, a.contrast_range);
  set_range(u.saturation, "--augmentation_random_saturation", a.saturation, a.saturation_range);
  if (u.no_augmentation) a.brightness = a.contrast = a.saturation = a.remove_points = false;

  c.loss.distill = train::parse_distill_loss(u.distill_loss);
  c.ensemble.method = train::parse_ensemble_method(u.ensemble_method);
  c.ensemble.combine = paper_chosen(u.view_combine, "--ensemble_view_combine", "min", "mean") ? train::ViewCombine::Mean
                                                                                               : train::ViewCombine::Min;
  c.ensemble.score = paper_chosen(u.ensemble_residual, "--ensemble_residual", "reference", "paper")
                         ? SsimScore::PaperOneMinusMean
                         : SsimScore::ReferenceClampedSum;
  c.loss.score = paper_chosen(u.structure_score, "--structure_score", "reference", "paper") ? SsimScore::PaperOneMinusMean
                                                                                          : SsimScore::ReferenceClampedSum;
  c.ensemble.deviation = paper_chosen(u.sparse_deviation, "--ensemble_sparse_deviation", "relative_dilated", "absolute_window")
                             ? train::SparseDeviation::AbsoluteWindow
                             : train::SparseDeviation::RelativeDilated;
  c.loss.norm = paper_chosen(u.distill_normalization, "--distill_normalization", "per_image_sum_q", "all_pixels")
                    ? train::DistillNorm::AllPixels
                    : train::DistillNorm::PerImageSumQ;
  c.validation_start_step = u.validation_start_step;
  c.seed = uint64_t(u.seed);
  c.max_steps = u.max_steps;
}

int run(const std::vector<std::string>& args) {
  // --dataset, --model and --paper_variants set the defaults every other flag starts from.
  Unbound u;
  u.dataset = cli::peek_flag(args, "--dataset", "void");
  u.model = cli::peek_flag(args, "--model", "student");
  u.paper_variants = cli::is_true(cli::peek_flag(args, "--paper_variants", "0", true));
  if (u.dataset != "void" && u.dataset != "kitti")
    throw mondi::cli::UsageError("--dataset: expected void or kitti, got '" + u.dataset + "'");
  if (u.model != "student" && u.model != "kbnet")
    throw mondi::cli::UsageError("--model: expected student or kbnet, got '" + u.model + "'");
  train::TrainConfig c = train::reference_train_config(
      u.dataset == "kitti" ? model::Dataset::KITTI : model::Dataset::VOID, u.model == "kbnet", u.paper_variants);

  cli::Flags f("mondi train", kDescription);
  add_data_flags(f, c, u);
  add_model_flags(f, c, u);
  add_schedule_flags(f, c, u);
  add_augmentation_flags(f, c, u);
  add_objective_flags(f, c, u);
  add_run_flags(f, c, u);
  if (!f.parse(args)) return f.exit_code();
  if (u.threads > 0) omp_set_num_threads(u.threads);
  finish_config(f, c, u);

  train::Trainer trainer(c);
  auto v = trainer.run();
  if (v && ProcessGroup::world().rank() == 0) {
    const auto& m = v->summary.mean;
    std::printf("final validation (%lld images): MAE %.3f mm  RMSE %.3f mm  iMAE %.3f 1/km  iRMSE %.3f 1/km\n",
                (long long)v->summary.n_images, m.mae, m.rmse, m.imae, m.irmse);
  }
  return 0;
}

cli::Register reg{"train", "train the student with monitored distillation (or a baseline ensemble)", run, true};

}  // namespace
