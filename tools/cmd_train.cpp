// mondi train: monitored distillation (and its baselines) on the CPU. Flag names follow the
// reference's train_mondi.py wherever the concept is the same.
#include <omp.h>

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
    "--reference_intrinsics_bug (KB levels 2/3 use half-resolution K) and --stale_validity (validity map\n"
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

std::vector<int> to_1based(const std::vector<int>& v) {
  std::vector<int> o;
  for (int x : v) o.push_back(x + 1);
  return o;
}

int run(const std::vector<std::string>& args) {
  cli::Flags f("mondi train", kDescription);
  std::string image0, image1, sparse0, sparse1, gt0, gt1, K0, K1, fb0, fb1, pose0, root;
  std::vector<std::string> teachers0, teachers1;
  std::string val_image, val_sparse, val_K, val_gt;
  f.add_string("--train_image0_path", "list of training image triplets [t-d | t | t+d] (left camera)", &image0, "", true);
  f.add_string("--train_image1_path", "list of right-camera triplets (stereo, KITTI)", &image1, "");
  f.add_string("--train_sparse_depth0_path", "list of sparse depth PNGs (uint16, m*256)", &sparse0, "", true);
  f.add_string("--train_sparse_depth1_path", "right-camera sparse depth list", &sparse1, "");
  f.add_string("--train_ground_truth0_path", "ground-truth list (used only for summaries, never for training)", &gt0, "");
  f.add_string("--train_ground_truth1_path", "right-camera ground-truth list", &gt1, "");
  f.add_strings("--train_teacher_output0_paths", "one list of teacher depth PNGs per teacher (ensemble order)",
                &teachers0, {});
  f.add_strings("--train_teacher_output1_paths", "right-camera teacher lists", &teachers1, {});
  f.add_string("--train_intrinsics0_path", "list of K files (.npy or 3x3 text)", &K0, "", true);
  f.add_string("--train_intrinsics1_path", "right-camera K list", &K1, "");
  f.add_string("--train_focal_length_baseline0_path", "list of [f, B] .npy files (stereo)", &fb0, "");
  f.add_string("--train_focal_length_baseline1_path", "right-camera [f, B] list", &fb1, "");
  f.add_string("--train_pose0_path", "list of true relative-pose files (synthetic data, for --use_given_pose)", &pose0, "");
  f.add_string("--data_root", "folder relative list entries resolve against (default: current folder)", &root, "");
  f.add_string("--val_image_path", "validation image list (single frames)", &val_image, "");
  f.add_string("--val_sparse_depth_path", "validation sparse depth list", &val_sparse, "");
  f.add_string("--val_intrinsics_path", "validation K list", &val_K, "");
  f.add_string("--val_ground_truth_path", "validation ground-truth list", &val_gt, "");

  std::string dataset, model_name;
  int n_batch, n_height, n_width;
  f.add_string("--dataset", "void or kitti: sets pool sizes, depth range, crop, removal range, eval caps, alpha", &dataset, "void");
  f.add_string("--model", "student (5.3 M) or kbnet (6.96 M)", &model_name, "student");
  f.add_int("--n_batch", "samples per batch", &n_batch, 8, mondi::cli::between(1, 4096));
  f.add_int("--n_height", "training crop height (0 = dataset default: VOID 448, KITTI 320)", &n_height, 0, mondi::cli::between(32, 16384).or_value(0));
  f.add_int("--n_width", "training crop width (0 = dataset default: VOID 576, KITTI 768)", &n_width, 0, mondi::cli::between(32, 16384).or_value(0));

  std::vector<int> min_pools, max_pools, filt_img, filt_dep, n_convs, res_bp, res_ds, filt_dec;
  double min_pred, max_pred;
  std::string init, act;
  bool intr_bug;
  f.add_ints("--min_pool_sizes_sparse_to_dense_pool", "min-pool sizes (default: dataset's)", &min_pools, {}, mondi::cli::between(1, 1025));
  f.add_ints("--max_pool_sizes_sparse_to_dense_pool", "max-pool sizes (default: dataset's)", &max_pools, {}, mondi::cli::between(1, 1025));
  f.add_ints("--n_filters_encoder_image", "image filters per encoder level", &filt_img, {}, mondi::cli::between(1, 4096));
  f.add_ints("--n_filters_encoder_depth", "depth filters per encoder level", &filt_dep, {}, mondi::cli::between(1, 4096));
  f.add_ints("--n_convolutions_encoder", "convolutions per encoder level", &n_convs, {}, mondi::cli::between(1, 64));
  f.add_ints("--resolutions_backprojection", "0-based levels with calibrated backprojection (reference: 0 1 2 3)",
             &res_bp, {}, mondi::cli::between(0, 16));
  f.add_ints("--resolutions_depthwise_separable_encoder", "1-based levels with depthwise-separable convs (reference: 4 5)",
             &res_ds, {}, mondi::cli::between(1, 16));
  f.add_ints("--n_filters_decoder", "decoder filters", &filt_dec, {}, mondi::cli::between(1, 4096));
  f.add_double("--min_predict_depth", "m of depth = m/(sigmoid(o)+m/M) (0 = dataset default)", &min_pred, 0, mondi::cli::above(0, 1e4).or_value(0));
  f.add_double("--max_predict_depth", "M (0 = dataset default)", &max_pred, 0, mondi::cli::above(0, 1e4).or_value(0));
  f.add_string("--weight_initializer", "xavier_normal or kaiming_normal", &init, "xavier_normal");
  f.add_string("--activation_func", "leaky_relu or relu", &act, "leaky_relu");
  f.add_bool("--reference_intrinsics_bug", "reproduce the reference's half-resolution K at KB levels 2/3", &intr_bug, false);

  std::vector<std::string> supervision;
  bool given_pose;
  std::vector<double> lr_depth, lr_pose, aug_probs;
  std::vector<int> sched_depth, sched_pose, aug_sched;
  f.add_strings("--supervision_types", "monocular and/or stereo", &supervision, {"monocular"});
  f.add_bool("--use_given_pose", "use the true relative poses (--train_pose0_path) instead of PoseNet", &given_pose, false);
  f.add_doubles("--learning_rates_depth", "piecewise learning rates of the depth net", &lr_depth, {5e-4, 2e-4, 5e-5}, mondi::cli::above(0, 1));
  f.add_ints("--learning_schedule_depth", "1-based epochs after which the next rate starts", &sched_depth, {15, 20, 50}, mondi::cli::between(1, 1e6));
  f.add_doubles("--learning_rates_pose", "pose net rates (default: the depth net's)", &lr_pose, {}, mondi::cli::above(0, 1));
  f.add_ints("--learning_schedule_pose", "pose net schedule (default: the depth net's)", &sched_pose, {}, mondi::cli::between(1, 1e6));
  f.add_doubles("--augmentation_probabilities", "augmentation gate probabilities", &aug_probs, {1.0}, mondi::cli::between(0, 1));
  f.add_ints("--augmentation_schedule", "epochs for the probabilities (-1 = never switch)", &aug_sched, {-1}, mondi::cli::between(1, 1e6).or_value(-1));

  bool swap, stale, no_aug, mirror_cx;
  std::vector<double> remove_pts, bright, contrast, satur;
  f.add_bool("--augmentation_random_swap",
             "KITTI left/right swap with horizontal flip (default: on for --dataset kitti with both cameras' lists, "
             "as the reference KITTI script; --no_augmentation_random_swap turns it off)", &swap, false);
  f.add_bool("--mirror_cx_on_swap", "mirror cx on the swap flip (the reference does not)", &mirror_cx, false);
  f.add_doubles("--augmentation_random_remove_points", "removal fraction range (default: dataset's; -1 disables)",
                &remove_pts, {}, mondi::cli::between(0, 1).or_value(-1));
  f.add_doubles("--augmentation_random_brightness", "brightness range (-1 disables)", &bright, {0.8, 1.2}, mondi::cli::above(0, 10).or_value(-1));
  f.add_doubles("--augmentation_random_contrast", "contrast range (-1 disables)", &contrast, {0.8, 1.2}, mondi::cli::above(0, 10).or_value(-1));
  f.add_doubles("--augmentation_random_saturation", "saturation range (-1 disables)", &satur, {0.8, 1.2}, mondi::cli::between(0, 10).or_value(-1));
  f.add_bool("--stale_validity", "keep the pre-removal validity map (reference behaviour)", &stale, false);
  f.add_bool("--no_augmentation", "disable every augmentation except the crop", &no_aug, false);

  double w_stereo, w_mono, w_color, w_struct, w_sparse, w_md, temp, alpha, w_smooth, wd_depth, wd_pose, delta;
  int dil_k, epoch_pose, single_teacher;
  std::string loss_func, method, combine, residual, deviation, norm;
  bool paper;
  f.add_double("--w_stereo", "weight of stereo reconstruction terms", &w_stereo, 1.0, mondi::cli::between(0, 1e6));
  f.add_double("--w_monocular", "weight of temporal reconstruction terms", &w_mono, 1.0, mondi::cli::between(0, 1e6));
  f.add_double("--w_color", "w_co, colour consistency", &w_color, 0.15, mondi::cli::between(0, 1e6));
  f.add_double("--w_structure", "w_st, structural consistency", &w_struct, 0.85, mondi::cli::between(0, 1e6));
  f.add_double("--w_sparse_depth", "w_sz, sparse depth consistency", &w_sparse, 0.0, mondi::cli::between(0, 1e6));
  f.add_double("--w_ensemble_depth", "w_md, distillation", &w_md, 1.0, mondi::cli::between(0, 1e6));
  f.add_double("--w_ensemble_temperature", "lambda of the monitor Q = exp(-lambda E)", &temp, 0.1, mondi::cli::between(0, 1e6));
  f.add_double("--w_sparse_select_ensemble", "alpha of beta = 1 - exp(-alpha Z) (-1 = dataset default: VOID 1.0, KITTI 0.001)",
               &alpha, -1, mondi::cli::between(0, 1e6).or_value(-1));
  f.add_int("--sparse_select_dilate_kernel_size", "k of the sparse min-dilation", &dil_k, 3, mondi::cli::between(1, 101));
  f.add_double("--w_smoothness", "w_sm (-1 = 0, or 0.1 with --paper_variants)", &w_smooth, -1, mondi::cli::between(0, 1e6).or_value(-1));
  f.add_double("--w_weight_decay_depth", "Adam weight decay of the depth net", &wd_depth, 0, mondi::cli::between(0, 1));
  f.add_double("--w_weight_decay_pose", "Adam weight decay of the pose net", &wd_pose, 0, mondi::cli::between(0, 1));
  f.add_string("--loss_func_ensemble_depth", "l1, l2 or smoothl1", &loss_func, "l1");
  f.add_int("--epoch_pose_for_ensemble", "1-based epoch from which temporal views enter teacher selection (1 = no warm-up)", &epoch_pose, 10, mondi::cli::between(0, 1e6));
  f.add_string("--ensemble_method", "mondi, mondi_no_beta, mean, median, random, single, none", &method, "mondi");
  f.add_int("--ensemble_teacher", "teacher index for --ensemble_method single", &single_teacher, 0, mondi::cli::between(0, 1023));
  f.add_double("--ensemble_overwrite_delta", "sparse overwrite threshold in metres (0 disables)", &delta, 0.3, mondi::cli::between(0, 1e3));
  f.add_string("--ensemble_view_combine", "min (code) or mean (paper) over views", &combine, "");
  f.add_string("--ensemble_residual", "selection residual: reference (sum clamp((1-SSIM)/2)) or paper (1-SSIM)",
               &residual, "");
  std::string structure_score;
  f.add_string("--structure_score", "l_st residual: reference (sum clamp((1-SSIM)/2)) or paper (1-SSIM)",
               &structure_score, "");
  double max_target;
  f.add_double("--max_target_depth",
               "valid range of distillation targets in metres: pixels whose distilled depth exceeds it leave l_md "
               "and go to the unsupervised terms (0 = no cap, as the reference; e.g. a depth camera's range)",
               &max_target, 0, mondi::cli::above(0, 1e4).or_value(0));
  bool overwrite_all;
  f.add_bool("--ensemble_overwrite_all_methods",
             "apply the sparse overwrite to mean, median, random and single too (the released code: mondi only)",
             &overwrite_all, false);
  f.add_string("--ensemble_sparse_deviation", "relative_dilated (code) or absolute_window (paper)", &deviation, "");
  f.add_string("--distill_normalization", "per_image_sum_q (code) or all_pixels (paper)", &norm, "");
  f.add_bool("--paper_variants", "use the paper's equations wherever paper and code disagree", &paper, false);

  double min_eval, max_eval;
  std::string ckpt, resume, restore;
  int n_ckpt, n_summary, val_start, seed, max_steps, threads;
  bool quiet, no_bg;
  f.add_double("--min_evaluate_depth", "evaluation lower cap (-1 = dataset default)", &min_eval, -1, mondi::cli::between(0, 1e4).or_value(-1));
  f.add_double("--max_evaluate_depth", "evaluation upper cap (-1 = dataset default)", &max_eval, -1, mondi::cli::above(0, 1e4).or_value(-1));
  f.add_string("--checkpoint_path", "output folder", &ckpt, "", true);
  f.add_int("--n_checkpoint", "steps between checkpoints (and validations)", &n_ckpt, 1000, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_int("--n_summary", "steps between PNG summaries (0 = never)", &n_summary, 1000, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_int("--validation_start_step", "first step that validates", &val_start, 0, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_string("--resume", "continue bit-exactly from a checkpoint of this trainer", &resume, "");
  f.add_string("--depth_model_restore_path", "initialise the depth net from a checkpoint", &restore, "");
  f.add_int("--seed", "seed of every random draw (init, data order, augmentation, teacher draws)", &seed, 1, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_int("--max_steps", "stop after this many steps (-1 = the whole schedule)", &max_steps, -1, mondi::cli::between(0, mondi::cli::kIntMax).or_value(-1));
  f.add_int("--n_thread", "OpenMP threads (0 = OMP_NUM_THREADS or all cores; results do not depend on it)", &threads, 0, mondi::cli::between(0, kMaxThreads));
  f.add_bool("--quiet", "no progress output", &quiet, false);
  f.add_bool("--no_background_loader", "load batches on the training thread", &no_bg, false);
  bool skip_bad, skip_nonfinite, no_check;
  f.add_bool("--skip_bad_samples",
             "drop (and count) training samples whose sparse map has no point or a teacher map is all zero; "
             "without it such a sample is an error naming the file", &skip_bad, false);
  f.add_bool("--no_data_check", "skip the start-up scan of sparse and teacher maps", &no_check, false);
  f.add_bool("--skip_nonfinite_steps",
             "skip (and count) the update of a step whose loss or gradient is not finite; without it the run stops "
             "and saves the state of the last good step", &skip_nonfinite, false);
  if (!f.parse(args)) return f.exit_code();
  if (threads > 0) omp_set_num_threads(threads);

  const bool kitti = dataset == "kitti";
  if (!kitti && dataset != "void") throw std::invalid_argument("--dataset: expected void or kitti, got '" + dataset + "'");
  train::TrainConfig c;
  auto stream = [](std::string image, std::string sparse, std::string gt, std::string K, std::string fb,
                   std::string pose, std::vector<std::string> teachers) {
    data::StreamLists s;
    s.image = std::move(image);
    s.sparse_depth = std::move(sparse);
    s.ground_truth = std::move(gt);
    s.intrinsics = std::move(K);
    s.focal_length_baseline = std::move(fb);
    s.pose = std::move(pose);
    s.teachers = std::move(teachers);
    return s;
  };
  c.train_data.stream0 = stream(image0, sparse0, gt0, K0, fb0, pose0, teachers0);
  c.train_data.root = root;
  if (!image1.empty()) c.train_data.stream1 = stream(image1, sparse1, gt1, K1, fb1, "", teachers1);
  if (!val_image.empty()) {
    data::DatasetConfig v;
    v.stream0.image = val_image;
    v.stream0.sparse_depth = val_sparse;
    v.stream0.intrinsics = val_K;
    v.stream0.ground_truth = val_gt;
    v.root = root;
    v.triplets = false;
    c.val_data = v;
  }

  const model::Dataset ds = kitti ? model::Dataset::KITTI : model::Dataset::VOID;
  if (model_name == "student") c.depth_net = model::DepthNetConfig::student(ds);
  else if (model_name == "kbnet") c.depth_net = model::DepthNetConfig::kbnet(ds);
  else throw std::invalid_argument("--model: expected student or kbnet, got '" + model_name + "'");
  if (!min_pools.empty()) c.depth_net.min_pool_sizes = min_pools;
  if (!max_pools.empty()) c.depth_net.max_pool_sizes = max_pools;
  if (!filt_img.empty()) c.depth_net.image_filters = c.depth_net.fused_filters = filt_img;
  if (!filt_dep.empty()) c.depth_net.depth_filters = filt_dep;
  if (!n_convs.empty()) c.depth_net.convs_per_level = n_convs;
  if (f.was_set("--resolutions_backprojection")) c.depth_net.backprojection_levels = to_1based(res_bp);
  if (f.was_set("--resolutions_depthwise_separable_encoder")) c.depth_net.depthwise_separable_levels = res_ds;
  if (!filt_dec.empty()) c.depth_net.decoder_filters = filt_dec;
  if (min_pred > 0) c.depth_net.min_depth = min_pred;
  if (max_pred > 0) c.depth_net.max_depth = max_pred;
  c.depth_net.initializer = init;
  c.depth_net.activation = model::parse_activation(act);
  c.depth_net.reference_intrinsics_bug = intr_bug;

  c.monocular = c.stereo = false;
  for (auto& s : supervision) {
    if (s == "monocular") c.monocular = true;
    else if (s == "stereo") c.stereo = true;
    else throw std::invalid_argument("--supervision_types: unknown type '" + s + "' (monocular, stereo)");
  }
  c.use_given_pose = given_pose;
  c.lr_depth = train::PiecewiseSchedule(lr_depth, sched_depth, "--learning_rates_depth/--learning_schedule_depth");
  c.lr_pose = lr_pose.empty() ? c.lr_depth
                              : train::PiecewiseSchedule(lr_pose, sched_pose.empty() ? sched_depth : sched_pose,
                                                         "--learning_rates_pose/--learning_schedule_pose");
  c.aug_prob = train::PiecewiseSchedule(aug_probs, aug_sched, "--augmentation_probabilities/--augmentation_schedule");

  c.augment = kitti ? data::AugmentConfig::kitti_reference() : data::AugmentConfig::void_reference();
  if (n_height > 0) c.augment.crop_height = n_height;
  if (n_width > 0) c.augment.crop_width = n_width;
  c.augment.random_swap = f.was_set("--augmentation_random_swap") ? swap : kitti && !image1.empty();
  c.augment.mirror_cx = mirror_cx;
  c.augment.stale_validity = stale;
  auto range2 = [&](const std::vector<double>& v, const char* flag, bool& on, std::array<double, 2>& r) {
    if (v.empty()) return;
    if (v.size() == 1 && v[0] < 0) {
      on = false;
      return;
    }
    if (v.size() != 2 || v[0] > v[1]) throw std::invalid_argument(std::string(flag) + ": expected two values LO HI");
    on = true;
    r = {v[0], v[1]};
  };
  range2(remove_pts, "--augmentation_random_remove_points", c.augment.remove_points, c.augment.remove_range);
  range2(bright, "--augmentation_random_brightness", c.augment.brightness, c.augment.brightness_range);
  range2(contrast, "--augmentation_random_contrast", c.augment.contrast, c.augment.contrast_range);
  range2(satur, "--augmentation_random_saturation", c.augment.saturation, c.augment.saturation_range);
  if (no_aug) c.augment.brightness = c.augment.contrast = c.augment.saturation = c.augment.remove_points = false;

  c.loss.w_stereo = w_stereo;
  c.loss.w_monocular = w_mono;
  c.loss.w_color = w_color;
  c.loss.w_structure = w_struct;
  c.loss.w_sparse_depth = w_sparse;
  c.loss.w_ensemble_depth = w_md;
  c.loss.w_smoothness = w_smooth >= 0 ? w_smooth : paper ? 0.1 : 0.0;
  c.loss.distill = train::parse_distill_loss(loss_func);
  c.ensemble.method = train::parse_ensemble_method(method);
  c.ensemble.single_teacher = single_teacher;
  c.ensemble.lambda = temp;
  c.ensemble.alpha = alpha >= 0 ? alpha : kitti ? 0.001 : paper ? 0.1 : 1.0;
  c.ensemble.dilate_kernel = dil_k;
  c.ensemble.overwrite_delta = delta;
  auto pick = [&](const std::string& v, const char* flag, const char* code, const char* paper_name) {
    if (v.empty()) return paper;
    if (v == code) return false;
    if (v == paper_name) return true;
    throw std::invalid_argument(std::string(flag) + ": expected " + code + " or " + paper_name + ", got '" + v + "'");
  };
  c.ensemble.combine = pick(combine, "--ensemble_view_combine", "min", "mean") ? train::ViewCombine::Mean
                                                                                 : train::ViewCombine::Min;
  c.ensemble.score = pick(residual, "--ensemble_residual", "reference", "paper") ? kernels::SsimScore::PaperOneMinusMean
                                                                                   : kernels::SsimScore::ReferenceClampedSum;
  c.loss.score = pick(structure_score, "--structure_score", "reference", "paper") ? kernels::SsimScore::PaperOneMinusMean
                                                                                 : kernels::SsimScore::ReferenceClampedSum;
  c.ensemble.overwrite_all_methods = overwrite_all;
  c.ensemble.max_target_depth = max_target;
  c.ensemble.deviation = pick(deviation, "--ensemble_sparse_deviation", "relative_dilated", "absolute_window")
                             ? train::SparseDeviation::AbsoluteWindow
                             : train::SparseDeviation::RelativeDilated;
  c.loss.norm = pick(norm, "--distill_normalization", "per_image_sum_q", "all_pixels") ? train::DistillNorm::AllPixels
                                                                                      : train::DistillNorm::PerImageSumQ;
  c.epoch_pose_for_ensemble = epoch_pose;
  c.n_batch = n_batch;
  c.weight_decay_depth = wd_depth;
  c.weight_decay_pose = wd_pose;
  c.eval_range = kitti ? eval::kKittiRange : eval::kVoidRange;
  if (min_eval >= 0) c.eval_range.min_depth = min_eval;
  if (max_eval >= 0) c.eval_range.max_depth = max_eval;
  c.checkpoint_path = ckpt;
  c.n_checkpoint = n_ckpt;
  c.n_summary = n_summary;
  c.validation_start_step = val_start;
  c.resume_path = resume;
  c.depth_model_restore_path = restore;
  c.seed = uint64_t(seed);
  c.max_steps = max_steps;
  c.quiet = quiet;
  c.background_loader = !no_bg;
  c.skip_bad_samples = skip_bad;
  c.check_data = !no_check;
  c.skip_nonfinite_steps = skip_nonfinite;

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
