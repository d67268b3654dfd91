#include "train/data/batch_loader.h"

#include "engine/sample_tree.h"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <string>

#include "engine/rng.h"

namespace mondi::data {
namespace {

// Stacks [H][W][C] (or [H][W]) float tensors into [N][H][W][C'] with an optional scale.
Tensor stack(const std::vector<const Tensor*>& parts, const Shape& shape, float scale) {
  Tensor out = Tensor::empty(shape);
  const int64_t per = out.numel() / int64_t(parts.size());
  float* d = out.data<float>();
  for (std::size_t n = 0; n < parts.size(); ++n) {
    const float* s = parts[n]->data<float>();
    if (scale == 1.0f) std::memcpy(d + int64_t(n) * per, s, std::size_t(per) * sizeof(float));
    else
      for (int64_t i = 0; i < per; ++i) d[int64_t(n) * per + i] = s[i] / scale;
  }
  return out;
}

}  // namespace

Batch collate(const std::vector<Sample>& samples) {
  if (samples.empty()) throw std::invalid_argument("collate: empty batch");
  const Sample& s0 = samples[0];
  const int64_t N = int64_t(samples.size()), H = s0.height(), W = s0.width();
  const int M = s0.n_teachers();
  for (const Sample& s : samples) {
    if (s.height() != H || s.width() != W)
      throw std::runtime_error("collate: sample " + s.image_path + " is " + std::to_string(s.height()) + "x" +
                               std::to_string(s.width()) + " but " + s0.image_path + " is " + std::to_string(H) +
                               "x" + std::to_string(W) + " (crop to a common size to batch them)");
    if (s.n_teachers() != M || s.has_triplet() != s0.has_triplet() || s.image_stereo.defined() != s0.image_stereo.defined() ||
        s.ground_truth.defined() != s0.ground_truth.defined() || s.has_pose != s0.has_pose)
      throw std::runtime_error("collate: sample " + s.image_path + " carries different fields than " + s0.image_path);
  }
  auto gather = [&](Tensor Sample::*field) {
    std::vector<const Tensor*> v;
    for (const Sample& s : samples) v.push_back(&(s.*field));
    return v;
  };
  Batch b;
  for (const Sample& s : samples) b.indices.push_back(s.index), b.streams.push_back(s.stream);
  b.whole = int64_t(samples.size());
  b.image = stack(gather(&Sample::image), {N, H, W, 3}, 255.0f);
  if (s0.has_triplet()) {
    b.image_prev = stack(gather(&Sample::image_prev), {N, H, W, 3}, 255.0f);
    b.image_next = stack(gather(&Sample::image_next), {N, H, W, 3}, 255.0f);
  }
  if (s0.image_stereo.defined()) b.image_stereo = stack(gather(&Sample::image_stereo), {N, H, W, 3}, 255.0f);
  b.sparse_depth = stack(gather(&Sample::sparse_depth), {N, H, W, 1}, 1.0f);
  b.validity = stack(gather(&Sample::validity), {N, H, W, 1}, 1.0f);
  if (s0.ground_truth.defined()) b.ground_truth = stack(gather(&Sample::ground_truth), {N, H, W, 1}, 1.0f);
  for (int m = 0; m < M; ++m) {
    Tensor t = Tensor::empty({N, H, W, 1});
    for (int64_t n = 0; n < N; ++n)
      std::memcpy(t.data<float>() + n * H * W, samples[std::size_t(n)].teachers.data<float>() + m * H * W,
                  std::size_t(H * W) * sizeof(float));
    b.teachers.push_back(t);
  }
  b.K = Tensor::empty({N, 3, 3});
  b.focal_baseline = Tensor::empty({N, 2});
  b.has_pose = s0.has_pose;
  if (b.has_pose) b.T_to_prev = Tensor::empty({N, 4, 4}), b.T_to_next = Tensor::empty({N, 4, 4});
  for (int64_t n = 0; n < N; ++n) {
    const Sample& s = samples[std::size_t(n)];
    b.K64.push_back(s.K);
    for (int i = 0; i < 9; ++i) b.K.data<float>()[n * 9 + i] = float(s.K[i]);
    for (int i = 0; i < 2; ++i) b.focal_baseline.data<float>()[n * 2 + i] = float(s.focal_baseline[i]);
    if (b.has_pose)
      for (int i = 0; i < 16; ++i) {
        b.T_to_prev.data<float>()[n * 16 + i] = float(s.T_to_prev[i]);
        b.T_to_next.data<float>()[n * 16 + i] = float(s.T_to_next[i]);
      }
  }
  return b;
}

Batch one_sample(const Batch& b, int64_t k) {
  if (k < 0 || k >= b.size()) throw std::out_of_range("one_sample: sample " + std::to_string(k) + " of " +
                                                      std::to_string(b.size()));
  auto pick = [k](const Tensor& t) -> Tensor {
    if (!t.defined()) return t;
    Shape s = t.shape();
    s[0] = 1;
    return t.slice_view(k * shape_numel(s), s).clone();
  };
  Batch o;
  o.epoch = b.epoch;
  o.batch_index = b.batch_index;
  o.indices = {b.indices[std::size_t(k)]};
  o.streams = {b.streams[std::size_t(k)]};
  o.whole = 1;
  o.image = pick(b.image), o.image_prev = pick(b.image_prev), o.image_next = pick(b.image_next);
  o.image_stereo = pick(b.image_stereo);
  o.sparse_depth = pick(b.sparse_depth), o.validity = pick(b.validity), o.ground_truth = pick(b.ground_truth);
  for (const Tensor& t : b.teachers) o.teachers.push_back(pick(t));
  o.K = pick(b.K);
  if (!b.K64.empty()) o.K64 = {b.K64[std::size_t(k)]};
  o.focal_baseline = pick(b.focal_baseline);
  o.has_pose = b.has_pose;
  o.T_to_prev = pick(b.T_to_prev), o.T_to_next = pick(b.T_to_next);
  if (!b.draws.empty()) o.draws = {b.draws[std::size_t(k)]};
  return o;
}

std::vector<int64_t> epoch_order(uint64_t seed, int epoch, int64_t n, bool shuffle) {
  std::vector<int64_t> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), int64_t(0));
  if (!shuffle) return order;
  const Rng rng(seed, stream_id("shuffle", uint64_t(uint32_t(epoch))));
  for (int64_t i = n - 1; i > 0; --i) {
    const int64_t j = int64_t(rng.below(uint64_t(i), uint64_t(i + 1)));
    std::swap(order[std::size_t(i)], order[std::size_t(j)]);
  }
  return order;
}

BatchLoader::BatchLoader(const Dataset& dataset, const Augmenter* augmenter, LoaderConfig config)
    : ds_(dataset), cfg_(config) {
  if (augmenter) aug_.emplace(*augmenter);
  if (cfg_.batch_size < 1) throw std::invalid_argument("batch loader: batch_size must be >= 1");
  if (cfg_.prefetch < 1) throw std::invalid_argument("batch loader: prefetch must be >= 1");
  if (cfg_.n_ranks < 1 || cfg_.rank < 0 || cfg_.rank >= cfg_.n_ranks)
    throw std::invalid_argument("batch loader: rank " + std::to_string(cfg_.rank) + " of " + std::to_string(cfg_.n_ranks));
  if (aug_ && aug_->config().random_swap && !ds_.stereo())
    throw std::invalid_argument("batch loader: the left/right swap augmentation needs a stereo dataset");
}

BatchLoader::~BatchLoader() { stop(); }

int64_t BatchLoader::batches_per_epoch() const { return (ds_.size() + cfg_.batch_size - 1) / cfg_.batch_size; }

Batch BatchLoader::make_batch(int epoch, int64_t b, double p_aug) const {
  return make_batch(epoch_order(cfg_.seed, epoch, ds_.size(), cfg_.shuffle), epoch, b, p_aug);
}

Batch BatchLoader::make_batch(const std::vector<int64_t>& order, int epoch, int64_t b, double p_aug) const {
  if (b < 0 || b >= batches_per_epoch())
    throw std::out_of_range("batch loader: batch " + std::to_string(b) + " out of range [0, " +
                            std::to_string(batches_per_epoch()) + ")");
  const int64_t begin = b * cfg_.batch_size, end = std::min<int64_t>(begin + cfg_.batch_size, ds_.size());
  const SampleRange mine = rank_slice(end - begin, cfg_.n_ranks, cfg_.rank);
  std::vector<Sample> samples;
  std::vector<AugmentDraws> draws;
  for (int64_t k = begin + mine.lo; k < begin + mine.hi; ++k) {
    const int64_t i = order[std::size_t(k)];
    Sample s = ds_.load(i, aug_ && aug_->swap(epoch, i) ? 1 : 0);
    draws.push_back(aug_ ? aug_->apply(s, epoch, i, p_aug) : AugmentDraws{});
    samples.push_back(std::move(s));
  }
  // A rank whose slice of a short last batch is empty gets a batch of no samples.
  Batch batch = samples.empty() ? Batch{} : collate(samples);
  batch.epoch = epoch;
  batch.batch_index = b;
  batch.whole = end - begin;
  batch.first = mine.lo;
  batch.draws = std::move(draws);
  return batch;
}

void BatchLoader::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  queue_.clear();
  error_ = nullptr;
  stop_ = false;
  done_ = false;
}

void BatchLoader::produce(int epoch, double p_aug, int64_t first) {
  const int64_t n = batches_per_epoch();
  for (int e = epoch;; ++e) {
    const std::vector<int64_t> order = e == epoch ? order_ : epoch_order(cfg_.seed, e, ds_.size(), cfg_.shuffle);
    const double p = e == epoch ? p_aug : cfg_.p_aug_for_epoch(e);
    for (int64_t b = e == epoch ? first : 0; b < n; ++b) {
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return stop_ || int(queue_.size()) < cfg_.prefetch; });
        if (stop_) return;
      }
      std::exception_ptr error;
      try {
        Batch batch = make_batch(order, e, b, p);
        std::lock_guard<std::mutex> lock(mu_);
        queue_.push_back(std::move(batch));
      } catch (...) {
        error = std::current_exception();
      }
      if (error) {  // published after the handler has released its own reference to the exception
        std::lock_guard<std::mutex> lock(mu_);
        error_ = std::move(error);
        error_epoch_ = e;
        done_ = true;
        cv_.notify_all();
        return;
      }
      cv_.notify_all();
    }
    if (!cfg_.p_aug_for_epoch || n == 0) break;  // an empty dataset has no next epoch to make
  }
  std::lock_guard<std::mutex> lock(mu_);
  done_ = true;
  cv_.notify_all();
}

void BatchLoader::start_epoch(int epoch, double p_aug, int64_t first_batch) {
  if (first_batch < 0 || first_batch > batches_per_epoch())
    throw std::out_of_range("batch loader: first batch " + std::to_string(first_batch) + " out of range");
  // The running thread has already gone on to this epoch at this probability: keep what it made.
  const bool went_on = worker_.joinable() && cfg_.p_aug_for_epoch && epoch == epoch_ + 1 && first_batch == 0 &&
                       next_batch_ == batches_per_epoch() && p_aug == cfg_.p_aug_for_epoch(epoch);
  if (!went_on) stop();
  started_ = true;
  epoch_ = epoch;
  p_aug_ = p_aug;
  next_batch_ = first_batch;
  if (went_on) return;
  order_ = epoch_order(cfg_.seed, epoch, ds_.size(), cfg_.shuffle);
  if (cfg_.background) {
    worker_ = std::thread(&BatchLoader::produce, this, epoch, p_aug, first_batch);
    ++threads_started_;
  }
}

bool BatchLoader::next(Batch& out) {
  if (!started_) throw std::logic_error("batch loader: next() before start_epoch()");
  if (!cfg_.background) {
    if (next_batch_ >= batches_per_epoch()) return false;
    out = make_batch(order_, epoch_, next_batch_++, p_aug_);
    return true;
  }
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return !queue_.empty() || done_; });
  if (!queue_.empty()) {
    if (queue_.front().epoch != epoch_) return false;  // this epoch is read; the thread went on to the next
    out = std::move(queue_.front());
    queue_.pop_front();
    ++next_batch_;
    lock.unlock();
    cv_.notify_all();
    return true;
  }
  if (error_ && error_epoch_ == epoch_) {
    std::exception_ptr e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
  return false;
}

}  // namespace mondi::data
