#pragma once
// Batches for training and validation. Per epoch the sample order is a seeded Fisher–Yates
// permutation, a pure function of (seed, epoch); the last partial batch is kept (docs/reference-behaviour.md §Schedule).
// Each sample is loaded (camera chosen by the augmenter's swap draw), augmented (keyed by epoch and
// sample index) and collated. A background thread can prepare the next batches while the caller
// computes; a bounded queue holds at most `prefetch` finished batches. Given the augmentation schedule
// (`p_aug_for_epoch`), the thread goes on into the following epoch, so an epoch's first batches are
// ready when it starts. Because every batch is a pure function of (seed, epoch, batch index, gate
// probability), the output is identical with or without the thread and regardless of timing. An error
// in the loader thread is rethrown by next() of the epoch it belongs to.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "train/data/augment.h"
#include "train/data/dataset.h"

namespace mondi::data {

struct Batch {
  int epoch = 0;
  int64_t batch_index = 0;
  std::vector<int64_t> indices;  // dataset indices of the samples, in batch order
  // With several processes a Batch holds the samples [first, first + size()) of a batch of `whole`.
  int64_t whole = 0, first = 0;
  std::vector<int> streams;      // camera used as "0" per sample
  Tensor image, image_prev, image_next, image_stereo;  // [N][H][W][3] in [0, 1] (/255); prev/next/stereo may be undefined
  Tensor sparse_depth, validity, ground_truth;          // [N][H][W][1]; ground_truth may be undefined
  std::vector<Tensor> teachers;                         // M tensors [N][H][W][1], ensemble order
  Tensor K;                                             // [N][3][3] float32 (cropped intrinsics)
  std::vector<Mat3> K64;                                // the same in double
  Tensor focal_baseline;                                // [N][2] float32 [f, B]
  bool has_pose = false;
  Tensor T_to_prev, T_to_next;                          // [N][4][4] float32 when has_pose
  std::vector<AugmentDraws> draws;                      // per sample (all false without an augmenter)
  int64_t size() const { return int64_t(indices.size()); }
};

// Sample k of `b` as a batch of one (tensors copied; whole = 1, first = 0).
Batch one_sample(const Batch& b, int64_t k);

// Stacks samples of equal size (throws naming the offending image otherwise); images are divided by 255.
Batch collate(const std::vector<Sample>& samples);

// The permutation of 0..n-1 used for `epoch` (identity when shuffle is off).
std::vector<int64_t> epoch_order(uint64_t seed, int epoch, int64_t n, bool shuffle = true);

struct LoaderConfig {
  int batch_size = 8;
  bool shuffle = true;
  uint64_t seed = 0;
  bool background = true;  // decode + augment in a loader thread
  int prefetch = 2;        // finished batches the queue may hold
  // With a background thread: the gate probability of every epoch. When set, the thread makes the next
  // epoch's batches once the current one is made, and start_epoch(e + 1, p_aug_for_epoch(e + 1)) after
  // epoch e was read to its end keeps them. Called on the loader thread, so it must be a pure function.
  std::function<double(int epoch)> p_aug_for_epoch;
  // Data parallelism: load only rank_slice(batch, n_ranks, rank) of each batch (engine/sample_tree.h).
  int rank = 0, n_ranks = 1;
};

class BatchLoader {
 public:
  // `dataset` must outlive the loader; `augmenter` may be null (no augmentation, stream 0).
  BatchLoader(const Dataset& dataset, const Augmenter* augmenter, LoaderConfig config);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  int64_t batches_per_epoch() const;
  // Begins `epoch` (any integer; the reference counts from 1) at batch `first_batch` (for resuming),
  // with augmentation gate probability p_aug. Stops any epoch still in flight, unless it is the epoch the
  // thread already went on to (see p_aug_for_epoch).
  void start_epoch(int epoch, double p_aug = 1.0, int64_t first_batch = 0);
  // The next batch of the current epoch; false when the epoch is exhausted. Rethrows loader errors.
  bool next(Batch& out);
  // Batch b of `epoch`, computed synchronously on the calling thread.
  Batch make_batch(int epoch, int64_t b, double p_aug) const;
  // Loader threads started so far: one per start_epoch, less the epochs the running thread went on to.
  int64_t threads_started() const { return threads_started_; }

 private:
  Batch make_batch(const std::vector<int64_t>& order, int epoch, int64_t b, double p_aug) const;
  void stop();
  void produce(int epoch, double p_aug, int64_t first);
  const Dataset& ds_;
  std::optional<Augmenter> aug_;
  LoaderConfig cfg_;

  bool started_ = false;
  int epoch_ = 0;
  double p_aug_ = 1.0;
  std::vector<int64_t> order_;
  int64_t next_batch_ = 0;  // synchronous mode: next batch to make; background: batches consumed

  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Batch> queue_;
  std::exception_ptr error_;
  int error_epoch_ = 0;
  bool stop_ = false, done_ = false;
  int64_t threads_started_ = 0;
};

}  // namespace mondi::data
