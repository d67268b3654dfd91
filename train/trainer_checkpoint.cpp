// Trainer state <-> checkpoint file (model/checkpoint.h). A training checkpoint holds
//   meta:    format=mondi-train, step, seed, depth_net.<config key>=value, adam_*.steps, best_*
//   tensors: depth.<param>, pose.<param> (incl. batch-norm statistics), adam_depth.{m,v}, adam_pose.{m,v}
// Data order, augmentation and teacher draws are pure functions of (seed, step), so these are all
// that a bit-exact resume needs.
#include <cstdio>
#include <stdexcept>

#include "model/checkpoint.h"
#include "train/trainer.h"

namespace mondi::train {
namespace {
// Round-trips exactly (17 significant digits), so a resumed run compares against the same value.
std::string exact(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
}  // namespace

void Trainer::save_checkpoint(const std::string& path) const {
  if (!root_) return;  // every process holds the same state; rank 0 writes it
  model::Checkpoint c;
  c.meta["format"] = "mondi-train";
  c.meta["step"] = std::to_string(step_);
  c.meta["seed"] = std::to_string(cfg_.seed);
  for (auto& [k, v] : depth_->config().to_kv()) c.meta["depth_net." + k] = v;
  c.meta["adam_depth.steps"] = std::to_string(opt_depth_->steps());
  model::add_params(c, "depth.", depth_->params());
  c.add("adam_depth.m", opt_depth_->m());
  c.add("adam_depth.v", opt_depth_->v());
  if (pose_) {
    c.meta["adam_pose.steps"] = std::to_string(opt_pose_->steps());
    model::add_params(c, "pose.", pose_->params());
    c.add("adam_pose.m", opt_pose_->m());
    c.add("adam_pose.v", opt_pose_->v());
  }
  if (!depth_bin_wins_.empty()) {
    Tensor w = Tensor::empty({int64_t(depth_bin_wins_.size())}, DType::F64);
    for (size_t i = 0; i < depth_bin_wins_.size(); ++i) w.data<double>()[i] = double(depth_bin_wins_[i]);
    c.add("stats.depth_bin_wins", w);
  }
  if (best_) {
    c.meta["best.mae"] = exact(best_->mae);
    c.meta["best.rmse"] = exact(best_->rmse);
    c.meta["best.imae"] = exact(best_->imae);
    c.meta["best.irmse"] = exact(best_->irmse);
  }
  model::save_checkpoint(path, c);
}

void Trainer::load_checkpoint(const std::string& path, bool weights_only) {
  model::Checkpoint c = model::load_checkpoint(path);
  if (c.meta_or("format", "") != "mondi-train" && !c.has("depth." + depth_->params().params().front().name))
    throw std::runtime_error("checkpoint " + path + ": not a training checkpoint of this trainer");
  model::load_params(c, "depth.", depth_->params(), path);
  if (weights_only) return;
  if (c.meta_or("seed", "") != std::to_string(cfg_.seed))
    throw std::invalid_argument("--resume " + path + ": checkpoint was trained with --seed " + c.meta_or("seed", "?") +
                                ", this run has --seed " + std::to_string(cfg_.seed) + " (a bit-exact resume needs the same)");
  step_ = std::stoll(c.meta_or("step", "0"));
  opt_depth_->m().copy_from(c.get("adam_depth.m"));
  opt_depth_->v().copy_from(c.get("adam_depth.v"));
  opt_depth_->set_steps(std::stoll(c.meta_or("adam_depth.steps", "0")));
  if (pose_) {
    if (!c.has("adam_pose.m")) throw std::runtime_error("checkpoint " + path + ": has no pose network to resume");
    model::load_params(c, "pose.", pose_->params(), path);
    opt_pose_->m().copy_from(c.get("adam_pose.m"));
    opt_pose_->v().copy_from(c.get("adam_pose.v"));
    opt_pose_->set_steps(std::stoll(c.meta_or("adam_pose.steps", "0")));
  }
  if (c.has("stats.depth_bin_wins") && c.get("stats.depth_bin_wins").numel() == int64_t(depth_bin_wins_.size()))
    for (size_t i = 0; i < depth_bin_wins_.size(); ++i)
      depth_bin_wins_[i] = int64_t(c.get("stats.depth_bin_wins").data<double>()[i]);
  if (c.meta.count("best.mae")) {
    eval::DepthMetrics m;
    m.mae = std::stod(c.meta.at("best.mae"));
    m.rmse = std::stod(c.meta.at("best.rmse"));
    m.imae = std::stod(c.meta.at("best.imae"));
    m.irmse = std::stod(c.meta.at("best.irmse"));
    best_ = m;
  }
}

}  // namespace mondi::train
