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
#include "engine/op_profile.h"
#include "engine/ops.h"
#include "engine/ops_geometry.h"
#include "engine/png.h"
#include "engine/process_group.h"
#include "engine/sample_scope.h"
#include "engine/sample_tree.h"
#include "train/pose_error.h"
#include "train/progress.h"
#include "train/reconstruction.h"
#include "train/summary_montage.h"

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
  set_remake_cheap_outputs(!cfg_.keep_activations);
  set_op_profiling(cfg_.profile);
  cfg_.depth_net.validate();
  // With several processes, rank 0 alone writes (checkpoints, logs, summaries) and talks.
  root_ = ProcessGroup::world().rank() == 0;
  if (!root_) cfg_.quiet = true;
  fs::create_directories(cfg_.checkpoint_path);
  if (const int n = root_ ? remove_stale_temps(cfg_.checkpoint_path) : 0; n > 0 && !cfg_.quiet)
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
  opt_depth_ = std::make_unique<Adam>(depth_->params(), AdamConfig{cfg_.adam_beta1, cfg_.adam_beta2, 1e-8, cfg_.weight_decay_depth});
  if (cfg_.monocular && !cfg_.use_given_pose) {
    pose_ = std::make_unique<model::PoseNet>(cfg_.pose_net, cfg_.seed + 1);
    opt_pose_ = std::make_unique<Adam>(pose_->params(), AdamConfig{cfg_.adam_beta1, cfg_.adam_beta2, 1e-8, cfg_.weight_decay_pose});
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
  // Reads only the sparse and teacher maps; samples in parallel (split over the processes), results
  // in sample order, the same on every process.
  const ProcessGroup& pg = ProcessGroup::world();
  const SampleRange mine = rank_slice(n * streams, pg.size(), pg.rank());
#pragma omp parallel for schedule(dynamic, 4)
  for (int64_t k = mine.lo; k < mine.hi; ++k) {
    try {
      why[std::size_t(k)] = train_ds_->defect(k / streams, int(k % streams));
    } catch (const std::exception& e) {
      error[std::size_t(k)] = e.what();
    }
  }
  if (pg.distributed()) {
    // Each finding as "<k> <0 defect | 1 error> <length> <text>".
    std::string found;
    for (int64_t k = mine.lo; k < mine.hi; ++k)
      for (int kind = 0; kind < 2; ++kind)
        if (const std::string& t = kind ? error[std::size_t(k)] : why[std::size_t(k)]; !t.empty())
          found += std::to_string(k) + " " + std::to_string(kind) + " " + std::to_string(t.size()) + " " + t;
    for (const std::string& part : pg.all_gather(found)) {
      std::size_t at = 0;
      while (at < part.size()) {
        std::size_t e1 = part.find(' ', at), e2 = part.find(' ', e1 + 1), e3 = part.find(' ', e2 + 1);
        const int64_t k = std::stoll(part.substr(at, e1 - at));
        const int kind = std::stoi(part.substr(e1 + 1, e2 - e1 - 1));
        const std::size_t len = std::stoull(part.substr(e2 + 1, e3 - e2 - 1));
        (kind ? error : why)[std::size_t(k)] = part.substr(e3 + 1, len);
        at = e3 + 1 + len;
      }
    }
  }
  for (const auto& e : error)
    if (!e.empty()) throw CollectiveError(e);
  std::vector<int64_t> bad;
  for (int64_t i = 0; i < n; ++i)
    for (int s = 0; s < streams; ++s)
      if (!why[std::size_t(i * streams + s)].empty()) {
        if (!cfg_.skip_bad_samples)
          throw CollectiveError(why[std::size_t(i * streams + s)] +
                                   "; fix or remove the sample, or pass --skip_bad_samples to drop such samples");
        if (bad.empty() || bad.back() != i) bad.push_back(i);
        if (!cfg_.quiet) std::fprintf(stderr, "mondi train: skipping %s\n", why[std::size_t(i * streams + s)].c_str());
      }
  if (bad.empty()) return;
  if (int64_t(bad.size()) == n) throw CollectiveError("every training sample is unusable (see above)");
  train_ds_->exclude(bad);
  if (root_)
    std::fprintf(stderr, "mondi train: --skip_bad_samples dropped %zu of %lld training samples; %lld remain\n", bad.size(),
               (long long)n, (long long)train_ds_->size());
}

// A step over a batch of B samples, of which this process holds [first, first + n):
//   1. the pose network runs on the n samples at once (its batch norm needs the batch; inside a
//      SampleScope its statistics and weight gradients sum over all B samples in the fixed tree);
//   2. the student runs forward and backward one sample at a time, on loss_n / B, and each sample's
//      gradient joins a tree sum over the batch (engine/sample_tree.h) — so the gradient has the same bits
//      for any number of processes, and only one sample's activations are alive at a time;
//   3. the pose tape gets the per-sample pose gradients and runs backward;
//   4. the tree sums are completed across processes and every process takes the same Adam step.
StepStats Trainer::train_step(const data::Batch& b, int epoch) {
  StepStats st;
  st.epoch = epoch;
  const ProcessGroup& pg = ProcessGroup::world();
  const int64_t B = b.whole, n_local = b.size();
  const SampleRange slice{b.first, b.first + n_local};
  const int M = int(b.teachers.size());
  if (cfg_.monocular && !b.image_prev.defined()) throw std::runtime_error("monocular supervision needs image triplets");

  // 1. Poses T_{t→τ} of the temporal views (previous, next): PoseNet(I_t, I_τ) or the given poses.
  std::vector<Var> pose_out;
  std::vector<Tensor> pose_value;
  std::shared_ptr<TapeSegment> pose_tape;
  if (cfg_.monocular) {
    if (cfg_.use_given_pose) {
      pose_value = {b.T_to_prev, b.T_to_next};
    } else {
      SampleScope scope({&pg, B, slice});
      for (const Tensor* src : {&b.image_prev, &b.image_next})
        pose_out.push_back(pose_from_axis_angle(pose_->forward(constant(b.image), constant(*src))));
      for (const Var& p : pose_out) pose_value.push_back(p.value());
      pose_tape = take_tape();
    }
  }

  // 2. The student, one sample at a time. Per-sample statistics are summed in the same tree:
  //    [loss, md, co, st, sm, sz | Σq, pixels, at_lo, at_hi, capped | wins per teacher | wins per (bin, teacher)].
  //    PoseNet against the true poses: [Σ‖t̂ − t‖, Σ‖t̂‖, Σ‖t‖, Σ rotation error (deg), views].
  enum { kLoss, kMd, kCo, kSt, kSm, kSz, kQ, kPixels, kAtLo, kAtHi, kCapped, kPoseT, kPoseTHat, kPoseTTrue, kPoseR,
         kPoseViews, kWins };
  const int64_t n_stats = kWins + M + int64_t(kDepthBins) * M;
  ParamStore& dparams = depth_->params();
  // Kept across steps, so its buffers are not faulted in anew each time.
  if (!grad_sum_) grad_sum_ = std::make_unique<TreeSum<float>>(B, slice, dparams.numel());
  grad_sum_->reset(B, slice);
  TreeSum<float>& grad_sum = *grad_sum_;
  TreeSum<double> stat_sum(B, slice, n_stats);
  std::vector<Tensor> pose_grad;
  for (const Var& p : pose_out) pose_grad.push_back(Tensor::zeros(p.shape()));
  const bool use_distillation = cfg_.ensemble.method != EnsembleMethod::None;
  const bool summary_due = cfg_.n_summary > 0 && (step_ + 1) % cfg_.n_summary == 0;
  const float inv_B = float(1.0 / double(B));
  for (int64_t k = 0; k < n_local; ++k) {
    const data::Batch s = data::one_sample(b, k);
    Var depth = depth_->forward(constant(s.image), constant(s.sparse_depth), constant(s.validity), s.K);

    std::vector<std::pair<Tensor, Var>> temporal;  // (source image, pose)
    if (cfg_.monocular) {
      const Tensor* src[2] = {&s.image_prev, &s.image_next};
      for (std::size_t v = 0; v < pose_value.size(); ++v) {
        Tensor p = pose_value[v].slice_view(k * 16, {1, 4, 4}).clone();
        temporal.push_back({*src[v], pose_out.empty() ? constant(p) : Var(p, true)});
      }
    }
    std::vector<Reconstruction> recon;
    for (auto& [src, pose] : temporal)
      recon.push_back({reconstruct_temporal(depth, src, s.K, pose), cfg_.loss.w_monocular});
    const bool have_stereo = cfg_.stereo && s.image_stereo.defined();
    if (have_stereo) recon.push_back({reconstruct_stereo(depth, s.image_stereo, s.focal_baseline), cfg_.loss.w_stereo});

    // Teacher residuals, selection and monitor — constants for backprop.
    EnsembleResult ens;
    {
      NoGrad ng;
      std::vector<EnsembleView> views;
      if (have_stereo) {
        EnsembleView v;
        v.kind = EnsembleView::Kind::Stereo;
        v.image = s.image_stereo;
        v.fb = Tensor::full({1}, double(s.focal_baseline.data<float>()[0] * s.focal_baseline.data<float>()[1]));
        views.push_back(v);
      }
      if (cfg_.monocular && epoch >= cfg_.epoch_pose_for_ensemble)
        for (auto& [src, pose] : temporal) {
          EnsembleView v;
          v.image = src;
          v.pose = pose.value();
          views.push_back(v);
        }
      const ProfileScope prof("teacher_selection");
      ens = select_teachers(cfg_.ensemble, s.image, s.teachers, views, s.K, s.sparse_depth, s.validity, cfg_.seed,
                            uint64_t(step_));
    }
    LossTerms loss = compute_loss(cfg_.loss, depth, s.image, recon, ens, s.sparse_depth, s.validity, use_distillation);
    {
      const ProfileScope prof("zero_grad", ProfilePhase::Backward);
      dparams.zero_grad();
    }
    backward(mul_scalar(loss.total, inv_B));
    {
      const ProfileScope prof("gradient_tree_sum", ProfilePhase::Backward);
      grad_sum.add(slice.lo + k, dparams.grads().data<float>());
    }
    for (std::size_t v = 0; v < pose_grad.size(); ++v) {
      const Tensor g = temporal[v].second.grad();
      std::copy(g.data<float>(), g.data<float>() + 16, pose_grad[v].data<float>() + k * 16);
    }

    const ProfileScope prof_stats("step_statistics");
    std::vector<double> row(std::size_t(n_stats), 0.0);
    row[kLoss] = loss.total_value, row[kMd] = loss.md, row[kCo] = loss.co, row[kSt] = loss.st;
    row[kSm] = loss.sm, row[kSz] = loss.sz;
    {
      const float* q = ens.monitor.data<float>();
      double qs = 0;
      for (int64_t i = 0; i < ens.monitor.numel(); ++i) qs += q[i];
      row[kQ] = qs;
      row[kPixels] = double(ens.monitor.numel());
      const float* d = depth.value().data<float>();
      const double lo = cfg_.depth_net.min_depth * 1.01, hi = cfg_.depth_net.max_depth * 0.99;
      int64_t at_lo = 0, at_hi = 0;
      for (int64_t i = 0; i < depth.value().numel(); ++i) at_lo += d[i] <= lo, at_hi += d[i] >= hi;
      row[kAtLo] = double(at_lo), row[kAtHi] = double(at_hi), row[kCapped] = double(ens.n_capped);
    }
    for (int i = 0; i < M; ++i) row[std::size_t(kWins + i)] = double(ens.wins[std::size_t(i)]);
    if (!ens.warmup && M > 0) {
      const float* dbar = ens.distilled.data<float>();
      const double bin_width = cfg_.depth_net.max_depth / kDepthBins;
      for (size_t p = 0; p < ens.winner.size(); ++p) {
        if (ens.winner[p] < 0 || dbar[p] <= 0) continue;
        const int bin = std::min(kDepthBins - 1, int(dbar[p] / bin_width));
        row[std::size_t(kWins + M + int64_t(bin) * M + ens.winner[p])] += 1;
      }
    }
    if (pose_ && s.has_pose) {
      const Tensor* truth[2] = {&s.T_to_prev, &s.T_to_next};
      for (std::size_t v = 0; v < temporal.size(); ++v) {
        const PoseError e = pose_error(temporal[v].second.value(), *truth[v]);
        row[kPoseT] += e.t_err, row[kPoseTHat] += e.t_norm_hat, row[kPoseTTrue] += e.t_norm, row[kPoseR] += e.r_err_deg;
        row[kPoseViews] += 1;
      }
    }
    stat_sum.add(slice.lo + k, row.data());
    st.warmup = ens.warmup;
    if (summary_due && slice.lo + k == 0) write_summary(s, depth, ens);
  }

  // 3. The pose network's backward, from the per-sample pose gradients.
  if (pose_) {
    const ProfileScope prof("zero_grad", ProfilePhase::Backward);
    pose_->params().zero_grad();
    put_tape(pose_tape);
    backward(pose_out, pose_grad);
  }

  // 4. Sums over the whole batch, the same on every process.
  {
    const ProfileScope prof("gradient_tree_sum", ProfilePhase::Backward);
    pg.finish(grad_sum, dparams.grads().data<float>());
  }
  std::vector<double> stats(static_cast<std::size_t>(n_stats));
  pg.finish(stat_sum, stats.data());
  st.loss.total_value = stats[kLoss] / double(B);
  st.loss.md = stats[kMd] / double(B), st.loss.co = stats[kCo] / double(B), st.loss.st = stats[kSt] / double(B);
  st.loss.sm = stats[kSm] / double(B), st.loss.sz = stats[kSz] / double(B);

  if (poison_step_ == step_ + 1) dparams.grads().data<float>()[0] = std::numeric_limits<float>::quiet_NaN();
  // No update from a non-finite loss or gradient: the weights stay those of the last good step.
  st.nonfinite = std::isfinite(st.loss.total_value) ? "" : "loss (" + std::to_string(st.loss.total_value) + ")";
  if (st.nonfinite.empty()) st.nonfinite = nonfinite_in(dparams.grads(), "depth-net gradient");
  if (st.nonfinite.empty() && pose_) st.nonfinite = nonfinite_in(pose_->params().grads(), "pose-net gradient");
  if (!st.nonfinite.empty()) return st;
  {
    const ProfileScope prof("adam", ProfilePhase::Backward);
    opt_depth_->step();
    if (opt_pose_) opt_pose_->step();
  }

  const double pixels = stats[kPixels];
  st.mean_q = stats[kQ] / pixels;
  int64_t total_wins = 0;
  for (int i = 0; i < M; ++i) {
    const int64_t w = int64_t(stats[std::size_t(kWins + i)]);
    wins_[std::size_t(i)] += w;
    total_wins += w;
  }
  for (int i = 0; i < M; ++i)
    st.win_fraction.push_back(total_wins ? stats[std::size_t(kWins + i)] / double(total_wins) : 0.0);
  for (int64_t j = 0; j < int64_t(kDepthBins) * M; ++j) depth_bin_wins_[std::size_t(j)] += int64_t(stats[std::size_t(kWins + M + j)]);
  st.at_min_depth = stats[kAtLo] / pixels;
  st.at_max_depth = stats[kAtHi] / pixels;
  st.capped_targets = stats[kCapped] / pixels;
  if (stats[kPoseViews] > 0) {
    st.pose_t_err_m = stats[kPoseT] / stats[kPoseViews];
    st.pose_t_ratio = stats[kPoseTHat] / stats[kPoseTTrue];
    st.pose_r_err_deg = stats[kPoseR] / stats[kPoseViews];
  }
  return st;
}

void Trainer::log_row(const StepStats& s) {
  if (!root_) return;
  if (!csv_.is_open()) {
    std::string header = "step,epoch,loss,loss_md,loss_co,loss_st,loss_sm,loss_sz,mean_q,warmup,lr_depth,lr_pose,"
                         "step_seconds,wait_seconds,skipped,at_min_depth,at_max_depth,capped_targets,mem_peak_live_mib,"
                         "mem_pool_mib,mem_rss_mib";
    for (size_t i = 0; i < s.win_fraction.size(); ++i) header += ",win_teacher" + std::to_string(i);
    if (logs_pose_error()) header += ",pose_t_err_m,pose_t_ratio,pose_r_err_deg";
    csv_ = LogFile((fs::path(cfg_.checkpoint_path) / "train_log.csv").string(), header);
  }
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%d,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%d,%.4g,%.4g,%.4f,%.4f,%d", (long long)s.step,
                s.epoch, s.loss.total_value, s.loss.md, s.loss.co, s.loss.st, s.loss.sm, s.loss.sz, s.mean_q,
                int(s.warmup), s.lr_depth, s.lr_pose, s.step_seconds, s.wait_seconds, int(!s.nonfinite.empty()));
  std::string row = buf;
  std::snprintf(buf, sizeof buf, ",%.5f,%.5f,%.5f,%.1f,%.1f,%.1f", s.at_min_depth, s.at_max_depth, s.capped_targets,
                s.mem_peak_live_mib, s.mem_pool_mib, s.mem_rss_mib);
  row += buf;
  for (double f : s.win_fraction) {
    std::snprintf(buf, sizeof buf, ",%.5f", f);
    row += buf;
  }
  if (logs_pose_error()) {
    std::snprintf(buf, sizeof buf, ",%.5f,%.4f,%.4f", s.pose_t_err_m, s.pose_t_ratio, s.pose_r_err_deg);
    row += buf;
  }
  csv_.append_line(row);
}

void Trainer::log_profile(const StepStats& s) {
  std::vector<ProfileEntry> prof = take_op_profile();
  if (!root_) return;
  if (!profile_log_.is_open())
    profile_log_ = LogFile((fs::path(cfg_.checkpoint_path) / "op_profile.csv").string(),
                           "step,op,phase,calls,seconds,gflop,shape");
  // The step's wall time outside every scope (data handed over, the loop's own code) and the wait
  // for the loader close the sum, so each step's rows add up to its step_seconds.
  double timed = 0;
  for (const ProfileEntry& e : prof) timed += e.seconds;
  std::string rows;
  char buf[256];
  for (const ProfileEntry& e : prof) {
    std::snprintf(buf, sizeof buf, ",%s,%lld,%.6f,%.4f,", phase_name(e.phase), (long long)e.calls, e.seconds,
                  e.flops * 1e-9);
    rows += std::to_string(s.step) + "," + e.name + buf + e.detail + "\n";
  }
  std::snprintf(buf, sizeof buf, "%lld,loader_wait,forward,1,%.6f,0,\n%lld,untimed,forward,1,%.6f,0,", (long long)s.step,
                s.wait_seconds, (long long)s.step, s.step_seconds - s.wait_seconds - timed);
  rows += buf;
  profile_log_.append_line(rows);
}

void Trainer::write_summary(const data::Batch& b, const Var& depth, const EnsembleResult& ens) {
  if (!root_) return;
  // One labelled picture of the batch's first sample (train/summary_montage.h), so a person can look
  // at what the teachers, the selection and the monitor do.
  const fs::path dir = fs::path(cfg_.checkpoint_path) / "summaries";
  fs::create_directories(dir);
  const int64_t H = b.image.dim(1), W = b.image.dim(2);
  auto map = [&](const Tensor& t) { return t.defined() ? sample_of(t, 0).reshape({H, W}) : Tensor(); };
  SummaryMaps m;
  m.image = sample_of(b.image, 0);
  m.sparse = map(b.sparse_depth);
  for (const Tensor& t : b.teachers) m.teachers.push_back(map(t));
  m.distilled = map(ens.distilled);
  if (!b.teachers.empty() && ens.winner.size() >= std::size_t(H * W))
    m.winner.assign(ens.winner.begin(), ens.winner.begin() + H * W);
  m.monitor = map(ens.monitor);
  m.student = map(depth.value());
  m.ground_truth = map(b.ground_truth);
  m.teacher_names = teacher_names_from_lists(cfg_.train_data.stream0.teachers);
  m.step = step_ + 1;
  m.fallback_lo = cfg_.depth_net.min_depth, m.fallback_hi = cfg_.depth_net.max_depth;
  write_png8((dir / ("step" + std::to_string(step_ + 1) + ".png")).string(), summary_montage(m));
}

void Trainer::write_selection_stats() const {
  if (!root_) return;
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
    for (int i = 0; i < M; ++i) (text += ',') += std::to_string(depth_bin_wins_[size_t(b) * M + i]);
    text += "\n";
  }
  write_file_atomic(path, text);
}

ValidationResult Trainer::validate() {
  ValidationResult r;
  r.step = step_;
  if (!val_ds_) return r;
  eval::ModelEvaluation me = eval::evaluate_model(*depth_, *val_ds_, cfg_.eval_range);
  r.summary = me.summary;
  r.input = me.summary_input;
  return r;
}

std::optional<ValidationResult> Trainer::run() {
  data::Augmenter augmenter(cfg_.augment, cfg_.seed);
  data::LoaderConfig lc;
  lc.batch_size = cfg_.n_batch;
  lc.seed = cfg_.seed;
  lc.background = cfg_.background_loader;
  lc.p_aug_for_epoch = [this](int epoch) { return cfg_.aug_prob.at_epoch(epoch); };
  // One batch ahead: a batch loads in a fraction of a step, and each one queued holds memory (about
  // 150 MB at batch 8 and 448x576 with 7 teachers).
  lc.prefetch = 1;
  const ProcessGroup& pg = ProcessGroup::world();
  lc.rank = pg.rank();
  lc.n_ranks = pg.size();
  if (pg.distributed()) {
    // Every process needs a sample of every batch (the pose network's batch norm runs on each).
    const int64_t n = train_ds_->size(), last = n % cfg_.n_batch == 0 ? cfg_.n_batch : n % cfg_.n_batch;
    if (std::min<int64_t>(cfg_.n_batch, n) < pg.size() || last < pg.size())
      throw std::invalid_argument("--n_batch " + std::to_string(cfg_.n_batch) + " with " + std::to_string(pg.size()) +
                                  " processes: every batch needs at least one sample per process, but " +
                                  std::to_string(n) + " training samples leave " +
                                  std::to_string(std::min<int64_t>(last, n)) +
                                  " in the last batch of an epoch; use fewer processes or change the data");
  }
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
  for (const char* log : {"train_log.csv", "validation.csv", "op_profile.csv"}) {
    const std::string path = (fs::path(cfg_.checkpoint_path) / log).string();
    // A resumed run replays the steps after its checkpoint: drop their rows so no step is logged
    // twice. A fresh run starts fresh logs.
    // (A run resumed at its last step validates that step again, so its row goes too.)
    if (!root_) continue;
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
      if (root_ && !val_log.is_open())
        val_log = LogFile((fs::path(cfg_.checkpoint_path) / "validation.csv").string(),
                          "step,mae_mm,rmse_mm,imae_per_km,irmse_per_km,n_images,best,input_mae_mm,input_rmse_mm");
      char row[320];
      std::snprintf(row, sizeof row, "%lld,%.3f,%.3f,%.3f,%.3f,%lld,%d,%.3f,%.3f", (long long)step_, m.mae, m.rmse,
                    m.imae, m.irmse, (long long)v.summary.n_images, int(is_best), v.input.mean.mae, v.input.mean.rmse);
      if (root_) val_log.append_line(row);
      if (!cfg_.quiet)
        std::fprintf(stderr, "\nvalidation step %lld: MAE %.2f RMSE %.2f iMAE %.2f iRMSE %.2f%s; at the input points MAE %.2f\n",
                     (long long)step_, m.mae, m.rmse, m.imae, m.irmse, is_best ? " (best)" : "", v.input.mean.mae);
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
      if (cfg_.profile) take_op_profile();  // what ran between steps (validation, checkpoints) is not the step's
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
      {
        const PoolStats ps = pool_stats();
        constexpr double kMiB = 1024.0 * 1024.0;
        s.mem_peak_live_mib = double(ps.bytes_live_peak) / kMiB;
        s.mem_pool_mib = double(ps.bytes_live + ps.bytes_cached) / kMiB;
        s.mem_rss_mib = double(resident_bytes()) / kMiB;
      }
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
          // Every process meets this step's reduced loss and gradient, so all end here together.
          throw CollectiveError("non-finite " + s.nonfinite + " at step " + std::to_string(step_ + 1) +
                                   "; no update was applied. " + kept +
                                   ". Lower the learning rate, check the inputs, or pass --skip_nonfinite_steps");
        }
        ++skipped_steps_;
        if (root_)
          std::fprintf(stderr, "\nmondi train: step %lld: non-finite %s, update skipped (%lld skipped so far)\n",
                     (long long)step_, s.nonfinite.c_str(), (long long)skipped_steps_);
      }
      if (cfg_.n_log > 0 && step_ % cfg_.n_log == 0) log_row(s);
      if (cfg_.profile) log_profile(s);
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
  if (skipped_steps_ > 0 && root_)
    std::fprintf(stderr, "mondi train: %lld step(s) had a non-finite loss or gradient and were skipped\n",
                 (long long)skipped_steps_);
  return last_val;
}

}  // namespace mondi::train
