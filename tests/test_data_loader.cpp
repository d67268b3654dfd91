#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <thread>

#include "data_fixture.h"
#include "engine/sample_tree.h"
#include "train/data/batch_loader.h"

using namespace mondi;
using namespace mondi::data;
using namespace mondi::data::testing;

namespace {

bool same(const Tensor& a, const Tensor& b) {
  if (a.defined() != b.defined()) return false;
  return !a.defined() || (a.shape() == b.shape() && a.to_vector() == b.to_vector());
}

bool same_batch(const Batch& a, const Batch& b) {
  bool ok = a.indices == b.indices && a.streams == b.streams && a.epoch == b.epoch && a.batch_index == b.batch_index;
  ok = ok && same(a.image, b.image) && same(a.image_prev, b.image_prev) && same(a.image_next, b.image_next);
  ok = ok && same(a.image_stereo, b.image_stereo) && same(a.sparse_depth, b.sparse_depth);
  ok = ok && same(a.validity, b.validity) && same(a.ground_truth, b.ground_truth) && same(a.K, b.K);
  ok = ok && a.teachers.size() == b.teachers.size();
  for (std::size_t m = 0; ok && m < a.teachers.size(); ++m) ok = same(a.teachers[m], b.teachers[m]);
  return ok;
}

std::vector<Batch> run_epoch(BatchLoader& loader, int epoch, double p_aug = 1.0, int64_t first = 0) {
  std::vector<Batch> out;
  loader.start_epoch(epoch, p_aug, first);
  Batch b;
  while (loader.next(b)) out.push_back(b);
  return out;
}

// 7 samples at 12x14 with 2 teachers, cropped to 8x10 by the KITTI augmentation, batches of 3.
struct LoaderSetup {
  TinySet set;
  Dataset ds;
  Augmenter aug;
  LoaderConfig lc;
  explicit LoaderSetup(const std::string& name)
      : set(make_tiny_set(name, 7, 12, 14, 2, true)), ds(tiny_config(set, true)), aug(crop_8x10(), 11) {
    lc.batch_size = 3;
    lc.seed = 21;
  }
  static AugmentConfig crop_8x10() {
    AugmentConfig cfg = AugmentConfig::kitti_reference();
    cfg.crop_height = 8, cfg.crop_width = 10;
    return cfg;
  }
};

// 6 samples at 6x7 without teachers or stereo, files not checked up front (so a test can remove one),
// batches of 2 in dataset order.
struct UncheckedSet {
  TinySet set;
  Dataset ds;
  LoaderConfig lc;
  explicit UncheckedSet(const std::string& name) : set(make_tiny_set(name, 6, 6, 7, 0, false)), ds(config(set)) {
    lc.batch_size = 2;
    lc.shuffle = false;
  }
  static DatasetConfig config(const TinySet& s) {
    DatasetConfig dc = tiny_config(s, false);
    dc.check_files_exist = false;
    return dc;
  }
};

}  // namespace

TEST_CASE("epoch order: a permutation, a pure function of (seed, epoch)") {
  auto a = epoch_order(3, 1, 50), b = epoch_order(3, 1, 50), c = epoch_order(3, 2, 50), d = epoch_order(4, 1, 50);
  CHECK(a == b);
  CHECK(a != c);
  CHECK(a != d);
  auto sorted = a;
  std::sort(sorted.begin(), sorted.end());
  for (int64_t i = 0; i < 50; ++i) CHECK(sorted[std::size_t(i)] == i);
  CHECK(epoch_order(3, 1, 5, false) == std::vector<int64_t>{0, 1, 2, 3, 4});
}

TEST_CASE("batches: shapes, last partial batch kept, /255 images, deterministic with and without the thread") {
  const LoaderSetup setup("loader");
  const Dataset& ds = setup.ds;
  const Augmenter& aug = setup.aug;
  LoaderConfig lc = setup.lc;
  lc.background = true;
  BatchLoader bg(ds, &aug, lc);
  CHECK(bg.batches_per_epoch() == 3);
  auto e1 = run_epoch(bg, 1);
  REQUIRE(e1.size() == 3);
  CHECK(e1[0].size() == 3);
  CHECK(e1[2].size() == 1);
  const Batch& b0 = e1[0];
  CHECK(b0.image.shape() == Shape{3, 8, 10, 3});
  CHECK(b0.image_prev.shape() == Shape{3, 8, 10, 3});
  CHECK(b0.image_stereo.shape() == Shape{3, 8, 10, 3});
  CHECK(b0.sparse_depth.shape() == Shape{3, 8, 10, 1});
  CHECK(b0.ground_truth.shape() == Shape{3, 8, 10, 1});
  REQUIRE(b0.teachers.size() == 2);
  CHECK(b0.teachers[1].shape() == Shape{3, 8, 10, 1});
  CHECK(b0.K.shape() == Shape{3, 3, 3});
  CHECK(b0.focal_baseline.shape() == Shape{3, 2});
  CHECK(b0.has_pose);
  auto v = b0.image.to_vector();
  CHECK(*std::max_element(v.begin(), v.end()) <= 1.0);
  CHECK(*std::max_element(v.begin(), v.end()) > 0.9);
  std::vector<int64_t> all;
  for (auto& b : e1) all.insert(all.end(), b.indices.begin(), b.indices.end());
  CHECK(all == epoch_order(21, 1, 7));
  int swapped = 0;
  for (auto& b : e1)
    for (int st : b.streams) swapped += st;
  CHECK(swapped > 0);  // with 7 samples at p = 0.5 (this seed swaps some)

  // Same batches from a second loader, from the synchronous path and from make_batch.
  BatchLoader bg2(ds, &aug, lc);
  auto again = run_epoch(bg2, 1);
  LoaderConfig sync = lc;
  sync.background = false;
  BatchLoader fg(ds, &aug, sync);
  auto direct = run_epoch(fg, 1);
  REQUIRE(again.size() == 3);
  REQUIRE(direct.size() == 3);
  for (int k = 0; k < 3; ++k) {
    CHECK(same_batch(e1[std::size_t(k)], again[std::size_t(k)]));
    CHECK(same_batch(e1[std::size_t(k)], direct[std::size_t(k)]));
    CHECK(same_batch(e1[std::size_t(k)], fg.make_batch(1, k, 1.0)));
  }
  // A slow consumer gets the same data.
  bg2.start_epoch(1);
  Batch slow;
  for (int k = 0; k < 3; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    REQUIRE(bg2.next(slow));
    CHECK(same_batch(slow, e1[std::size_t(k)]));
  }
  CHECK_FALSE(bg2.next(slow));
  // Another epoch reshuffles; resuming at batch 1 reproduces the tail.
  auto e2 = run_epoch(bg, 2);
  CHECK(e2[0].indices != e1[0].indices);
  auto tail = run_epoch(bg, 2, 1.0, 1);
  REQUIRE(tail.size() == 2);
  CHECK(same_batch(tail[0], e2[1]));
  CHECK(same_batch(tail[1], e2[2]));
  std::filesystem::remove_all(setup.set.dir);
}

TEST_CASE("a loader thread that goes on into the next epoch gives the same batches, and restarts when guessed wrong") {
  const LoaderSetup setup("loader_next_epoch");
  LoaderConfig lc = setup.lc;
  lc.background = false;
  const BatchLoader fg(setup.ds, &setup.aug, lc);
  const auto p_of = [](int epoch) { return epoch == 2 ? 0.25 : 1.0; };
  const auto expect = [&](const std::vector<Batch>& got, int epoch, double p, int64_t first = 0) {
    REQUIRE(got.size() == std::size_t(fg.batches_per_epoch() - first));
    for (std::size_t k = 0; k < got.size(); ++k) CHECK(same_batch(got[k], fg.make_batch(epoch, first + int64_t(k), p)));
  };
  lc.background = true;
  lc.prefetch = 1;
  lc.p_aug_for_epoch = p_of;
  BatchLoader bg(setup.ds, &setup.aug, lc);
  // Epochs read to their end, in order, at the schedule's probabilities: one thread for all three.
  expect(run_epoch(bg, 1, p_of(1)), 1, p_of(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the thread has made epoch 2's first batch
  expect(run_epoch(bg, 2, p_of(2)), 2, p_of(2));
  expect(run_epoch(bg, 3, p_of(3)), 3, p_of(3));
  CHECK(bg.threads_started() == 1);
  // Anything else restarts: another probability, a skipped epoch, a resume inside an epoch, an epoch
  // left before its end.
  expect(run_epoch(bg, 4, 0.5), 4, 0.5);
  CHECK(bg.threads_started() == 2);
  expect(run_epoch(bg, 6, p_of(6)), 6, p_of(6));
  CHECK(bg.threads_started() == 3);
  expect(run_epoch(bg, 7, p_of(7), 1), 7, p_of(7), 1);
  CHECK(bg.threads_started() == 4);
  bg.start_epoch(8, p_of(8));
  Batch b;
  REQUIRE(bg.next(b));
  expect(run_epoch(bg, 9, p_of(9)), 9, p_of(9));
  CHECK(bg.threads_started() == 5);
  std::filesystem::remove_all(setup.set.dir);
}

TEST_CASE("an error in the epoch the loader thread went on to is raised in that epoch, not before") {
  UncheckedSet u("loader_err_next");
  std::filesystem::remove(u.set.dir / "cam0/3_sparse.png");  // sample 3: batch 1 of every epoch
  LoaderConfig lc = u.lc;
  lc.p_aug_for_epoch = [](int) { return 1.0; };
  BatchLoader loader(u.ds, nullptr, lc);
  loader.start_epoch(1, 1.0, 2);  // epoch 1 from its last batch, which loads
  Batch b;
  REQUIRE(loader.next(b));
  CHECK(b.indices == std::vector<int64_t>{4, 5});
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // epoch 2's batch 1 has failed by now
  CHECK_FALSE(loader.next(b));
  loader.start_epoch(2);
  REQUIRE(loader.next(b));
  CHECK(b.epoch == 2);
  CHECK(b.indices == std::vector<int64_t>{0, 1});
  const std::string e = error_of([&] { loader.next(b); });
  CHECK(e.find("3_sparse.png: file not found") != std::string::npos);
  CHECK(loader.threads_started() == 1);
  std::filesystem::remove_all(u.set.dir);
}

TEST_CASE("a rank's loader holds its slice of each batch, and one_sample cuts a batch into samples") {
  const LoaderSetup setup("loader_ranks");
  const Dataset& ds = setup.ds;
  const Augmenter& aug = setup.aug;
  LoaderConfig lc = setup.lc;
  lc.background = false;
  BatchLoader whole(ds, &aug, lc);
  const auto all = run_epoch(whole, 2);
  for (int ranks = 1; ranks <= 3; ++ranks)
    for (int r = 0; r < ranks; ++r) {
      LoaderConfig mine = lc;
      mine.rank = r, mine.n_ranks = ranks;
      BatchLoader part(ds, &aug, mine);
      const auto got = run_epoch(part, 2);
      REQUIRE(got.size() == all.size());
      for (std::size_t b = 0; b < all.size(); ++b) {
        const SampleRange sl = rank_slice(all[b].size(), ranks, r);
        CHECK(got[b].whole == all[b].size());
        CHECK(got[b].first == sl.lo);
        REQUIRE(got[b].size() == sl.size());
        // Each sample the rank holds is that sample of the whole batch, augmentation included.
        for (int64_t k = 0; k < sl.size(); ++k) {
          Batch x = one_sample(got[b], k), y = one_sample(all[b], sl.lo + k);
          x.batch_index = y.batch_index;
          CHECK(same_batch(x, y));
        }
      }
    }
  CHECK_THROWS(one_sample(all[0], 3));
  LoaderConfig bad = lc;
  bad.rank = 2, bad.n_ranks = 2;
  CHECK_THROWS(BatchLoader(ds, &aug, bad));
  std::filesystem::remove_all(setup.set.dir);
}

TEST_CASE("loader thread errors are rethrown in the consumer; shutdown mid-epoch is clean") {
  UncheckedSet u("loader_err");
  const TinySet& s = u.set;
  const Dataset& ds = u.ds;
  const LoaderConfig lc = u.lc;
  {
    BatchLoader early(ds, nullptr, lc);  // destroyed while the thread is blocked on a full queue
    early.start_epoch(1);
    Batch b;
    REQUIRE(early.next(b));
    CHECK(b.indices == std::vector<int64_t>{0, 1});
    CHECK_FALSE(b.image_stereo.defined());
    CHECK(b.teachers.empty());
  }
  std::filesystem::remove(s.dir / "cam0/3_sparse.png");
  BatchLoader loader(ds, nullptr, lc);
  loader.start_epoch(1);
  Batch b;
  REQUIRE(loader.next(b));
  std::string e = error_of([&] { loader.next(b); });
  CHECK(e.find("cam0_sparse_depth.txt:4") != std::string::npos);
  CHECK(e.find("3_sparse.png: file not found") != std::string::npos);
  CHECK_FALSE(loader.next(b));
  CHECK_THROWS_AS(BatchLoader(ds, nullptr, lc).next(b), std::logic_error);

  AugmentConfig swap = AugmentConfig::none();
  swap.random_swap = true;
  Augmenter aug(swap, 1);
  CHECK_THROWS_WITH_AS(BatchLoader(ds, &aug, lc), "batch loader: the left/right swap augmentation needs a stereo dataset",
                       std::invalid_argument);
  std::filesystem::remove_all(s.dir);
}

TEST_CASE("collate rejects samples of different sizes, naming them") {
  TinySet s = make_tiny_set("collate", 2, 6, 7, 0, false);
  Dataset ds(tiny_config(s, false));
  Sample a = ds.load(0), b = ds.load(1);
  b.image = Tensor::zeros({5, 7, 3});
  std::string e = error_of([&] { collate({a, b}); });
  CHECK(e.find("is 5x7 but") != std::string::npos);
  CHECK(e.find("0_image.png is 6x7") != std::string::npos);
  std::filesystem::remove_all(s.dir);
}
