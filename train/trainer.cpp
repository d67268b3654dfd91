#include "train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <filesystem>
#include <stdexcept>

#include "engine/allocator.h"
#include "engine/colormap.h"
#include "engine/ops.h"
#include "engine/ops_geometry.h"
#include "engine/png.h"
#include "train/progress.h"
#include "train/reconstruction.h"

namespace mondi::train {

namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// "" when every element of `t` (float32) is finite, else `what`. Tests the exponent bits so the loop
// vectorises; NaN and ±inf are exactly the values whose exponent field is all ones.
std::string nonfinite_in(const Tensor& t, const std::string& what) {
  if (!t.defined()) return {};
  const uint32_t* p = static_cast<const uint32_t*>(t.raw());
  uint32_t bad = 0;
  for (int64_t i = 0; i < t.numel(); ++i) bad |= uint32_t((p[i] & 0x7F800000u) == 0x7F800000u);
  return bad ? what : std::string();
}

// Slice sample n of an [N][...] tensor as [...] (copy).
Tensor sample_of(const Tensor& t, int64_t n) {
  Shape s(t.shape().begin() + 1, t.shape().end());
  return t.slice_view(n * shape_numel(s), s).clone();
}

}  // namespace

Trainer::Trainer(TrainConfig cfg) : cfg_(std::move(cfg)) {
  if (cfg_.checkpoint_path.empty()) throw std::invalid_argument("--checkpoint_path is required");
  if (!cfg_.monocular && !cfg_.stereo && cfg_.ensemble.method == EnsembleMethod::None)
    throw std::invalid_argument("--supervision_types: with --ensemble_method none at least one of monocular, stereo "
                                "is needed");
  if (cfg_.n_batch < 1) throw std::invalid_argument("--n_batch must be positive");
  cfg_.depth_net.validate();
  fs::create_directories(cfg_.checkpoint_path);
  if (const int n = remove_stale_temps(cfg_.checkpoint_path); n > 0 && !cfg_.quiet)
    std::fprintf(stderr, "mondi train: removed %d temporary file(s) left by an interrupted run in %s\n", n,
                 cfg_.checkpoint_path.c_str());

  train_ds_ = std::make_unique<data::Dataset>(cfg_.train_data);
  if (cfg_.check_data) check_training_data();
  // Fault injection for the tests of the non-finite path: MONDI_TEST_POISON_STEP=<n> makes one
  // weight gradient NaN at step n.
  if (const char* v = std::getenv("MONDI_TEST_POISON_STEP")) poison_step_ = std::strtoll(v, nullptr, 10);
  if (cfg_.ensemble.method != EnsembleMethod::None && train_ds_->n_teachers() == 0)
    throw std::invalid_argument(std::string("--ensemble_method ") + ensemble_method_name(cfg_.ensemble.method) +
                                " needs teacher outputs (--train_teacher_output0_paths)");
  if (cfg_.stereo && !train_ds_->stereo())
    throw std::invalid_argument("--supervision_types stereo needs the right-camera lists (--train_image1_path ...)");
  if (cfg_.use_given_pose && !train_ds_->has_pose())
    throw std::invalid_argument("--use_given_pose needs --train_pose0_path (true relative poses)");
  if (cfg_.val_data) val_ds_ = std::make_unique<data::Dataset>(*cfg_.val_data);

  depth_ = std::make_unique<model::DepthNet>(cfg_.depth_net, cfg_.seed);
  opt_depth_ = std::make_unique<Adam>(depth_->params(), AdamConfig{0.9, 0.999, 1e-8, cfg_.weight_decay_depth});
  if (cfg_.monocular && !cfg_.use_given_pose) {
    pose_ = std::make_unique<model::PoseNet>(cfg_.pose_net, cfg_.seed + 1);
    opt_pose_ = std::make_unique<Adam>(pose_->params(), AdamConfig{0.9, 0.999, 1e-8, cfg_.weight_decay_pose});
  }
  wins_.assign(train_ds_->n_teachers(), 0);
  depth_bin_wins_.assign(size_t(kDepthBins) * train_ds_->n_teachers(), 0);
  if (!cfg_.depth_model_restore_path.empty()) load_checkpoint(cfg_.depth_model_restore_path, true);
  if (!cfg_.resume_path.empty()) load_checkpoint(cfg_.resume_path);
}

Trainer::~Trainer() = default;

void Trainer::check_training_data() {
  const int64_t n = train_ds_->size();
  const int streams = train_ds_->stereo() ? 2 : 1;
  std::vector<std::string> why(std::size_t(n * streams));
  std::vector<std::string> error(std::size_t(n * streams));
  // Reads only the sparse and teacher maps; samples in parallel, results in sample order.
#pragma omp parallel for schedule(dynamic, 4)
  for (int64_t k = 0; k < n * streams; ++k) {
    try {
      why[std::size_t(k)] = train_ds_->defect(k / streams, int(k % streams));
    } catch (const std::exception& e) {
      error[std::size_t(k)] = e.what();
    }
  }
  for (const auto& e : error)
    if (!e.empty()) throw std::runtime_error(e);
  std::vector<int64_t> bad;
  for (int64_t i = 0; i < n; ++i)
    for (int s = 0; s < streams; ++s)
      if (!why[std::size_t(i * streams + s)].empty()) {
        if (!cfg_.skip_bad_samples)
          throw std::runtime_error(why[std::size_t(i * streams + s)] +
                                   "; fix or remove the sample, or pass --skip_bad_samples to drop such samples");
        if (bad.empty() || bad.back() != i) bad.push_back(i);
        if (!cfg_.quiet) std::fprintf(stderr, "mondi train: skipping %s\n", why[std::size_t(i * streams + s)].c_str());
      }
  if (bad.empty()) return;
  if (int64_t(bad.size()) == n) throw std::runtime_error("every training sample is unusable (see above)");
  train_ds_->exclude(bad);
  std::fprintf(stderr, "mondi train: --skip_bad_samples dropped %zu of %lld training samples; %lld remain\n", bad.size(),
               (long long)n, (long long)train_ds_->size());
}

StepStats Trainer::train_step(const data::Batch& b, int epoch) {
  StepStats st;
  st.epoch = epoch;
  const int64_t N = b.size();
  const Tensor& K = b.K;

  // Student forward.
  Var depth = depth_->forward(constant(b.image), constant(b.sparse_depth), constant(b.validity), K);

  // Poses T_{t→τ} for the temporal views: PoseNet(I_t, I_τ) or the given true poses.
  std::vector<std::pair<Tensor, Var>> temporal;  // (source image, pose)
  if (cfg_.monocular) {
    if (!b.image_prev.defined()) throw std::runtime_error("monocular supervision needs image triplets");
    auto pose_for = [&](const Tensor& src, const Tensor& given) -> Var {
      if (cfg_.use_given_pose) return constant(given);
      return pose_from_axis_angle(pose_->forward(constant(b.image), constant(src)));
    };
    temporal.push_back({b.image_prev, pose_for(b.image_prev, b.T_to_prev)});
    temporal.push_back({b.image_next, pose_for(b.image_next, b.T_to_next)});
  }

  // Reconstructions of I_t from every view.
  std::vector<Reconstruction> recon;
  for (auto& [src, pose] : temporal)
    recon.push_back({reconstruct_temporal(depth, src, K, pose), cfg_.loss.w_monocular});
  const bool have_stereo = cfg_.stereo && b.image_stereo.defined();
  if (have_stereo) recon.push_back({reconstruct_stereo(depth, b.image_stereo, b.focal_baseline), cfg_.loss.w_stereo});

  // Teacher residuals, selection and monitor — constants for backprop.
  EnsembleResult ens;
  {
    NoGrad ng;
    std::vector<EnsembleView> views;
    if (have_stereo) {
      EnsembleView v;
      v.kind = EnsembleView::Kind::Stereo;
      v.image = b.image_stereo;
      v.fb = Tensor::empty({N});
      for (int64_t n = 0; n < N; ++n)
        v.fb.data<float>()[n] = b.focal_baseline.data<float>()[2 * n] * b.focal_baseline.data<float>()[2 * n + 1];
      views.push_back(v);
    }
    if (cfg_.monocular && epoch >= cfg_.epoch_pose_for_ensemble)
      for (auto& [src, pose] : temporal) {
        EnsembleView v;
        v.image = src;
        v.pose = pose.value();
        views.push_back(v);
      }
    ens = select_teachers(cfg_.ensemble, b.image, b.teachers, views, K, b.sparse_depth, b.validity, cfg_.seed,
                          uint64_t(step_));
  }

  st.loss = compute_loss(cfg_.loss, depth, b.image, recon, ens, b.sparse_depth, b.validity,
                         cfg_.ensemble.method != EnsembleMethod::None);

  depth_->params().zero_grad();
  if (pose_) pose_->params().zero_grad();
  backward(st.loss.total);
  if (poison_step_ == step_ + 1) depth_->params().grads().data<float>()[0] = std::numeric_limits<float>::quiet_NaN();
  // No update from a non-finite loss or gradient: the weights stay those of the last good step.
  st.nonfinite = std::isfinite(st.loss.total_value) ? "" : "loss (" + std::to_string(st.loss.total_value) + ")";
  if (st.nonfinite.empty()) st.nonfinite = nonfinite_in(depth_->params().grads(), "depth-net gradient");
  if (st.nonfinite.empty() && pose_) st.nonfinite = nonfinite_in(pose_->params().grads(), "pose-net gradient");
  if (!st.nonfinite.empty()) return st;
  opt_depth_->step();
  if (opt_pose_) opt_pose_->step();

  // Statistics.
  double qsum = 0;
  const float* q = ens.monitor.data<float>();
  for (int64_t i = 0; i < ens.monitor.numel(); ++i) qsum += q[i];
  st.mean_q = qsum / double(ens.monitor.numel());
  int64_t total_wins = 0;
  for (size_t i = 0; i < ens.wins.size(); ++i) {
    wins_[i] += ens.wins[i];
    total_wins += ens.wins[i];
  }
  for (auto w : ens.wins) st.win_fraction.push_back(total_wins ? double(w) / double(total_wins) : 0.0);
  if (!ens.warmup && !ens.wins.empty()) {
    const float* dbar = ens.distilled.data<float>();
    const double bin_width = cfg_.depth_net.max_depth / kDepthBins;
    const int M = int(ens.wins.size());
    for (size_t p = 0; p < ens.winner.size(); ++p) {
      if (ens.winner[p] < 0 || dbar[p] <= 0) continue;
      const int bin = std::min(kDepthBins - 1, int(dbar[p] / bin_width));
      ++depth_bin_wins_[size_t(bin) * M + ens.winner[p]];
    }
  }
  st.warmup = ens.warmup;
  {
    const float* d = depth.value().data<float>();
    const int64_t n = depth.value().numel();
    const double lo = cfg_.depth_net.min_depth * 1.01, hi = cfg_.depth_net.max_depth * 0.99;
    int64_t at_lo = 0, at_hi = 0;
    for (int64_t i = 0; i < n; ++i) at_lo += d[i] <= lo, at_hi += d[i] >= hi;
    st.at_min_depth = double(at_lo) / double(n);
    st.at_max_depth = double(at_hi) / double(n);
    st.capped_targets = double(ens.n_capped) / double(n);
  }
  if (cfg_.n_summary > 0 && (step_ + 1) % cfg_.n_summary == 0) write_summary(b, depth, ens);
  return st;
}

void Trainer::log_row(const StepStats& s) {
  if (!csv_.is_open()) {
    std::string header = "step,epoch,loss,loss_md,loss_co,loss_st,loss_sm,loss_sz,mean_q,warmup,lr_depth,lr_pose,"
                         "step_seconds,wait_seconds,skipped,at_min_depth,at_max_depth,capped_targets";
    for (size_t i = 0; i < s.win_fraction.size(); ++i) header += ",win_teacher" + std::to_string(i);
    csv_ = LogFile((fs::path(cfg_.checkpoint_path) / "train_log.csv").string(), header);
  }
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%d,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%d,%.4g,%.4g,%.4f,%.4f,%d", (long long)s.step,
                s.epoch, s.loss.total_value, s.loss.md, s.loss.co, s.loss.st, s.loss.sm, s.loss.sz, s.mean_q,
                int(s.warmup), s.lr_depth, s.lr_pose, s.step_seconds, s.wait_seconds, int(!s.nonfinite.empty()));
  std::string row = buf;
  std::snprintf(buf, sizeof buf, ",%.5f,%.5f,%.5f", s.at_min_depth, s.at_max_depth, s.capped_targets);
  row += buf;
  for (double f : s.win_fraction) {
    std::snprintf(buf, sizeof buf, ",%.5f", f);
    row += buf;
  }
  csv_.append_line(row);
}

void Trainer::write_summary(const data::Batch& b, const Var& depth, const EnsembleResult& ens) {
  // One PNG per map of the batch's first sample, so a person can look at what the monitor does.
  const fs::path dir = fs::path(cfg_.checkpoint_path) / "summaries" / ("step" + std::to_string(step_ + 1));
  fs::create_directories(dir);
  const int64_t H = b.image.dim(1), W = b.image.dim(2);
  const double lo = cfg_.depth_net.min_depth, hi = cfg_.depth_net.max_depth;
  Image8 rgb{int(H), int(W), 3, std::vector<uint8_t>(size_t(H * W * 3))};
  const float* im = b.image.data<float>();
  for (int64_t i = 0; i < H * W * 3; ++i) rgb.px[i] = uint8_t(std::clamp(im[i] * 255.0f + 0.5f, 0.0f, 255.0f));
  write_png8((dir / "image.png").string(), rgb);
  auto depth_png = [&](const Tensor& map_nhw1, const std::string& name, bool masked) {
    Tensor m = sample_of(map_nhw1, 0).reshape({H, W});
    Tensor mask;
    if (masked) {
      mask = Tensor::empty({H, W});
      for (int64_t i = 0; i < H * W; ++i) mask.data<float>()[i] = m.data<float>()[i] > 0 ? 1.0f : 0.0f;
    }
    write_png8((dir / name).string(), colorize(m, lo, hi, masked ? &mask : nullptr, true));
  };
  depth_png(b.sparse_depth, "sparse_depth.png", true);
  for (size_t i = 0; i < b.teachers.size(); ++i) depth_png(b.teachers[i], "teacher" + std::to_string(i) + ".png", true);
  if (ens.distilled.defined()) depth_png(ens.distilled, "distilled_depth.png", true);
  depth_png(depth.value(), "student_depth.png", false);
  if (b.ground_truth.defined()) depth_png(b.ground_truth, "ground_truth.png", true);
  {
    Tensor q = sample_of(ens.monitor, 0).reshape({H, W});
    write_png8((dir / "monitor_q.png").string(), colorize(q, 0.7, 1.0));
  }
  if (!b.teachers.empty()) {
    // Winning teacher per pixel, teacher i coloured at (i + 0.5)/M of the colour map.
    const int M = int(b.teachers.size());
    Image8 win{int(H), int(W), 3, std::vector<uint8_t>(size_t(H * W * 3), 0)};
    for (int64_t p = 0; p < H * W; ++p) {
      const int t = ens.winner[p];
      if (t < 0) continue;
      Rgb8 c = colormap_turbo((t + 0.5) / M);
      win.px[3 * p] = c.r;
      win.px[3 * p + 1] = c.g;
      win.px[3 * p + 2] = c.b;
    }
    write_png8((dir / "winning_teacher.png").string(), win);
  }
  if (b.ground_truth.defined()) {
    Tensor g = sample_of(b.ground_truth, 0).reshape({H, W});
    Tensor d = sample_of(depth.value(), 0).reshape({H, W});
    Tensor err = Tensor::zeros({H, W}), mask = Tensor::zeros({H, W});
    for (int64_t i = 0; i < H * W; ++i)
      if (g.data<float>()[i] > 0) {
        err.data<float>()[i] = std::abs(d.data<float>()[i] - g.data<float>()[i]);
        mask.data<float>()[i] = 1;
      }
    write_png8((dir / "student_abs_error.png").string(), colorize(err, 0.0, 0.5, &mask));
  }
}

void Trainer::write_selection_stats() const {
  const int M = int(wins_.size());
  if (M == 0) return;
  const std::string path = (fs::path(cfg_.checkpoint_path) / "selection_stats.csv").string();
  std::string text = "depth_min_m,depth_max_m";
  char buf[64];
  for (int i = 0; i < M; ++i) text += ",teacher" + std::to_string(i);
  text += "\n";
  const double w = cfg_.depth_net.max_depth / kDepthBins;
  for (int b = 0; b < kDepthBins; ++b) {
    std::snprintf(buf, sizeof buf, "%.3f,%.3f", b * w, (b + 1) * w);
    text += buf;
    for (int i = 0; i < M; ++i) text += "," + std::to_string(depth_bin_wins_[size_t(b) * M + i]);
    text += "\n";
  }
  write_file_atomic(path, text);
}

ValidationResult Trainer::validate() {
  ValidationResult r;
  r.step = step_;
  if (!val_ds_) return r;
  r.summary = eval::evaluate_model(*depth_, *val_ds_, cfg_.eval_range).summary;
  return r;
}

std::optional<ValidationResult> Trainer::run() {
  data::Augmenter augmenter(cfg_.augment, cfg_.seed);
  data::LoaderConfig lc;
  lc.batch_size = cfg_.n_batch;
  lc.seed = cfg_.seed;
  lc.background = cfg_.background_loader;
  data::BatchLoader loader(*train_ds_, &augmenter, lc);
  const int64_t per_epoch = loader.batches_per_epoch();
  const int n_epochs = cfg_.lr_depth.last_epoch();
  int64_t total = int64_t(n_epochs) * per_epoch;
  if (cfg_.max_steps >= 0) total = std::min(total, cfg_.max_steps);
  if (!cfg_.quiet)
    std::fprintf(stderr, "mondi train: %lld samples, %lld steps/epoch, %d epochs, %lld steps; depth net %lld params%s\n",
                 (long long)train_ds_->size(), (long long)per_epoch, n_epochs, (long long)total,
                 (long long)depth_->params().trainable_numel(),
                 pose_ ? (", pose net " + std::to_string(pose_->params().trainable_numel()) + " params").c_str() : "");
  Progress progress("train", total);
  std::optional<ValidationResult> last_val;
  for (const char* log : {"train_log.csv", "validation.csv"}) {
    const std::string path = (fs::path(cfg_.checkpoint_path) / log).string();
    // A resumed run replays the steps after its checkpoint: drop their rows so no step is logged
    // twice. A fresh run starts fresh logs.
    // (A run resumed at its last step validates that step again, so its row goes too.)
    if (!cfg_.resume_path.empty())
      trim_csv_log(path, std::string(log) == "validation.csv" && step_ >= total ? step_ - 1 : step_);
    else if (fs::is_regular_file(path)) fs::remove(path);
  }
  LogFile val_log;
  auto checkpoint_and_validate = [&](bool final) {
    if (val_ds_ && (step_ >= cfg_.validation_start_step || final)) {
      ValidationResult v = validate();
      last_val = v;
      const auto& m = v.summary.mean;
      // "Best" as the reference: more than 2 of the 4 metrics, rounded to 2 decimals, ≤ the best so far.
      auto r2 = [](double x) { return std::round(x * 100.0) / 100.0; };
      int better = 0;
      if (best_) {
        better += r2(m.mae) <= r2(best_->mae);
        better += r2(m.rmse) <= r2(best_->rmse);
        better += r2(m.imae) <= r2(best_->imae);
        better += r2(m.irmse) <= r2(best_->irmse);
      }
      const bool is_best = !best_ || better > 2;
      if (is_best) {
        best_ = m;
        save_checkpoint((fs::path(cfg_.checkpoint_path) / "best.mondi").string());
      }
      if (!val_log.is_open())
        val_log = LogFile((fs::path(cfg_.checkpoint_path) / "validation.csv").string(),
                          "step,mae_mm,rmse_mm,imae_per_km,irmse_per_km,n_images,best");
      char row[256];
      std::snprintf(row, sizeof row, "%lld,%.3f,%.3f,%.3f,%.3f,%lld,%d", (long long)step_, m.mae, m.rmse, m.imae,
                    m.irmse, (long long)v.summary.n_images, int(is_best));
      val_log.append_line(row);
      if (!cfg_.quiet)
        std::fprintf(stderr, "\nvalidation step %lld: MAE %.2f RMSE %.2f iMAE %.2f iRMSE %.2f%s\n", (long long)step_,
                     m.mae, m.rmse, m.imae, m.irmse, is_best ? " (best)" : "");
    }
    if (pile_steps_ > 0 && pile_sum_ / double(pile_steps_) > 0.1 && !cfg_.quiet)
      std::fprintf(stderr,
                   "\nmondi train: warning: %.1f%% of the predicted pixels sat at a depth bound (within 1%% of %g or %g m) "
                   "over the last %lld steps (columns at_min_depth, at_max_depth of train_log.csv); see "
                   "--max_target_depth\n",
                   100.0 * pile_sum_ / double(pile_steps_), cfg_.depth_net.min_depth, cfg_.depth_net.max_depth,
                   (long long)pile_steps_);
    pile_sum_ = 0, pile_steps_ = 0;
    // After the validation, so a checkpoint carries the best metrics up to and including its own step
    // and a resume from it takes the same "best" decisions as the uninterrupted run.
    last_checkpoint_ = (fs::path(cfg_.checkpoint_path) / ("checkpoint-" + std::to_string(step_) + ".mondi")).string();
    save_checkpoint(last_checkpoint_);
    save_checkpoint((fs::path(cfg_.checkpoint_path) / "last.mondi").string());
    write_selection_stats();
  };

  while (step_ < total) {
    const int epoch = int(step_ / per_epoch) + 1;
    const int64_t first = step_ % per_epoch;
    opt_depth_->set_lr(cfg_.lr_depth.at_epoch(epoch));
    if (opt_pose_) opt_pose_->set_lr(cfg_.lr_pose.at_epoch(epoch));
    loader.start_epoch(epoch, cfg_.aug_prob.at_epoch(epoch), first);
    data::Batch b;
    if (first == 0) std::fill(wins_.begin(), wins_.end(), 0);
    while (step_ < total) {
      auto t0 = std::chrono::steady_clock::now();
      if (!loader.next(b)) break;
      const double wait = seconds_since(t0);
      StepStats s = train_step(b, epoch);
      ++step_;
      s.step = step_;
      s.lr_depth = opt_depth_->lr();
      s.lr_pose = opt_pose_ ? opt_pose_->lr() : 0.0;
      s.wait_seconds = wait;
      s.step_seconds = seconds_since(t0);
      if (!s.nonfinite.empty()) {
        if (!cfg_.skip_nonfinite_steps) {
          // The weights in memory are those after step_ - 1: save them, if they are finite, so no good
          // work is lost, and say exactly what is on disk.
          --step_;
          std::string kept;
          const bool weights_ok = nonfinite_in(depth_->params().values(), "x").empty() &&
                                  (!pose_ || nonfinite_in(pose_->params().values(), "x").empty());
          if (weights_ok) {
            const std::string p = (fs::path(cfg_.checkpoint_path) / "last.mondi").string();
            save_checkpoint(p);
            kept = "the state after step " + std::to_string(step_) + " (the last good step) is saved as " + p;
          } else {
            kept = "the network's buffers are no longer finite, so nothing new was saved";
          }
          kept += last_checkpoint_.empty() ? "; no periodic checkpoint was written by this run"
                                           : "; the last periodic checkpoint is " + last_checkpoint_;
          throw std::runtime_error("non-finite " + s.nonfinite + " at step " + std::to_string(step_ + 1) +
                                   "; no update was applied. " + kept +
                                   ". Lower the learning rate, check the inputs, or pass --skip_nonfinite_steps");
        }
        ++skipped_steps_;
        std::fprintf(stderr, "\nmondi train: step %lld: non-finite %s, update skipped (%lld skipped so far)\n",
                     (long long)step_, s.nonfinite.c_str(), (long long)skipped_steps_);
      }
      if (cfg_.n_log > 0 && step_ % cfg_.n_log == 0) log_row(s);
      pile_sum_ += s.at_max_depth + s.at_min_depth, ++pile_steps_;
      if (!cfg_.quiet) {
        char extra[160];
        std::snprintf(extra, sizeof extra, "epoch %d loss %.4f md %.4f Q %.4f", epoch, s.loss.total_value, s.loss.md,
                      s.mean_q);
        progress.update(step_, extra);
      }
      if (cfg_.n_checkpoint > 0 && step_ % cfg_.n_checkpoint == 0 && step_ < total) checkpoint_and_validate(false);
      pool_trim_window();  // what this step (and a validation before it) no longer needs goes back
    }
  }
  checkpoint_and_validate(true);
  if (!cfg_.quiet) progress.finish();
  if (skipped_steps_ > 0)
    std::fprintf(stderr, "mondi train: %lld step(s) had a non-finite loss or gradient and were skipped\n",
                 (long long)skipped_steps_);
  return last_val;
}

}  // namespace mondi::train
