// The fixed tree over a batch's samples (engine/sample_tree.h): any split of the batch over processes,
// folded into frontiers and merged by cross_slice_merges(), gives the bits of the one-process sum; and
// the ops that reduce over samples inside a SampleScope agree with their plain versions.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <optional>

#include "engine/gradcheck.h"
#include "engine/ops.h"
#include "engine/rng.h"
#include "engine/sample_scope.h"
#include "engine/sample_tree.h"

using namespace mondi;

namespace {

// Leaves whose magnitudes span many binades, so a different association changes the bits.
std::vector<std::vector<float>> random_leaves(int64_t B, int64_t L, uint64_t seed) {
  Rng rng(seed, 1);
  std::vector<std::vector<float>> v(static_cast<std::size_t>(B), std::vector<float>(static_cast<std::size_t>(L)));
  uint64_t c = 0;
  for (auto& leaf : v)
    for (auto& x : leaf) {
      const double sign = rng.uniform(c) - 0.5, scale = std::pow(10.0, 8.0 * rng.uniform(c + 1));
      x = float(sign * scale);
      c += 2;
    }
  return v;
}

// What ProcessGroup::finish does across ranks, played out in one process.
std::vector<float> sum_over_simulated_ranks(const std::vector<std::vector<float>>& leaves, int n_ranks) {
  const int64_t B = int64_t(leaves.size()), L = int64_t(leaves[0].size());
  std::vector<std::map<int64_t, std::pair<int64_t, std::vector<float>>>> held(static_cast<std::size_t>(n_ranks));  // lo -> (hi, value)
  for (int r = 0; r < n_ranks; ++r) {
    const SampleRange s = rank_slice(B, n_ranks, r);
    TreeSum<float> t(B, s, L);
    for (int64_t i = s.lo; i < s.hi; ++i) t.add(i, leaves[std::size_t(i)].data());
    REQUIRE(t.complete());
    std::vector<SampleRange> expect = frontier_of(B, s);
    const auto nodes = t.frontier();
    REQUIRE(nodes.size() == expect.size());
    for (std::size_t k = 0; k < expect.size(); ++k) CHECK(nodes[k].range == expect[k]);
    for (auto& n : nodes) held[std::size_t(r)][n.range.lo] = {n.range.hi, std::vector<float>(n.data, n.data + L)};
    // The same frontier folded in place over contiguous partials.
    std::vector<float> flat;
    for (int64_t i = s.lo; i < s.hi; ++i) flat.insert(flat.end(), leaves[std::size_t(i)].begin(), leaves[std::size_t(i)].end());
    const auto in_place = fold_in_place(B, s, flat.data(), L);
    REQUIRE(in_place.size() == nodes.size());
    for (std::size_t k = 0; k < nodes.size(); ++k)
      CHECK(std::memcmp(in_place[k].data, nodes[k].data, std::size_t(L) * sizeof(float)) == 0);
  }
  for (const TreeMerge& m : cross_slice_merges(B, n_ranks)) {
    auto& left = held[std::size_t(m.left_rank)].at(m.lo);
    auto right = held[std::size_t(m.right_rank)].at(m.mid);
    REQUIRE(left.first == m.mid);
    REQUIRE(right.first == m.hi);
    held[std::size_t(m.right_rank)].erase(m.mid);
    for (int64_t i = 0; i < L; ++i) left.second[std::size_t(i)] += right.second[std::size_t(i)];
    left.first = m.hi;
  }
  int root = 0;
  while (rank_slice(B, n_ranks, root).size() == 0) ++root;
  const auto& top = held[std::size_t(root)].at(0);
  REQUIRE(top.first == B);
  return top.second;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("tree_split: the left child is the largest power of two below the node's size") {
  CHECK(tree_split(0, 2) == 1);
  CHECK(tree_split(0, 8) == 4);
  CHECK(tree_split(0, 6) == 4);
  CHECK(tree_split(3, 6) == 5);
  CHECK(tree_split(0, 5) == 4);
  CHECK_THROWS(tree_split(2, 3));
}

TEST_CASE("rank_slice: contiguous, in rank order, covering the batch") {
  for (int64_t B = 0; B <= 13; ++B)
    for (int N = 1; N <= 6; ++N) {
      int64_t at = 0;
      for (int r = 0; r < N; ++r) {
        const SampleRange s = rank_slice(B, N, r);
        CHECK(s.lo == at);
        CHECK(s.size() >= B / N);
        CHECK(s.size() <= (B + N - 1) / N);
        at = s.hi;
      }
      CHECK(at == B);
    }
  CHECK(rank_slice(8, 4, 2) == SampleRange{4, 6});
}

TEST_CASE("a tree sum has the same bits for every split of the batch over processes") {
  bool association_matters = false;
  for (int64_t B = 1; B <= 17; ++B) {
    const auto leaves = random_leaves(B, 37, uint64_t(B));
    const std::vector<float> want = tree_sum_reference(leaves);
    // A left-to-right sum is a different association: the test would see a wrong tree.
    std::vector<float> sequential = leaves[0];
    for (int64_t i = 1; i < B; ++i)
      for (std::size_t k = 0; k < sequential.size(); ++k) sequential[k] += leaves[std::size_t(i)][k];
    association_matters = association_matters || !same_bits(sequential, want);
    for (int N = 1; N <= B + 1; ++N) {
      CAPTURE(B);
      CAPTURE(N);
      CHECK(same_bits(sum_over_simulated_ranks(leaves, N), want));
    }
  }
  CHECK(association_matters);
}

TEST_CASE("TreeSum::reset reuses the buffers and gives the same sums") {
  const auto leaves = random_leaves(7, 5, 3);
  TreeSum<float> t(7, {0, 7}, 5);
  std::vector<float> a(5), b(5);
  for (int64_t i = 0; i < 7; ++i) t.add(i, leaves[std::size_t(i)].data());
  ProcessGroup::world().finish(t, a.data());
  t.reset(7, {0, 7});
  for (int64_t i = 0; i < 7; ++i) t.add(i, leaves[std::size_t(i)].data());
  ProcessGroup::world().finish(t, b.data());
  CHECK(same_bits(a, b));
  CHECK(same_bits(a, tree_sum_reference(leaves)));
}

TEST_CASE("TreeSum refuses samples out of order or outside its slice") {
  TreeSum<double> t(8, {2, 5}, 3);
  const double v[3] = {1, 2, 3};
  CHECK_THROWS(t.add(3, v));
  t.add(2, v);
  t.add(3, v);
  t.add(4, v);
  CHECK_THROWS(t.add(5, v));
  CHECK(t.complete());
  CHECK_THROWS(TreeSum<double>(4, {2, 5}, 1));
}

TEST_CASE("single process: finish returns the tree sum and sum_over_samples matches it") {
  const auto leaves = random_leaves(6, 11, 99);
  TreeSum<float> t(6, {0, 6}, 11);
  for (int64_t i = 0; i < 6; ++i) t.add(i, leaves[std::size_t(i)].data());
  std::vector<float> out(11);
  ProcessGroup::world().finish(t, out.data());
  CHECK(same_bits(out, tree_sum_reference(leaves)));
  std::vector<float> flat;
  for (auto& l : leaves) flat.insert(flat.end(), l.begin(), l.end());
  std::vector<float> out2(11);
  sum_over_samples(SampleBatch{&ProcessGroup::world(), 6, {0, 6}}, flat.data(), 11, out2.data());
  CHECK(same_bits(out2, out));
}

namespace {

double max_abs_diff(const Tensor& a, const Tensor& b) {
  const Tensor x = a.to(DType::F64), y = b.to(DType::F64);
  double m = 0;
  for (int64_t i = 0; i < x.numel(); ++i) m = std::max(m, std::abs(x.data<double>()[i] - y.data<double>()[i]));
  return m;
}

}  // namespace

TEST_CASE("batch_norm_train and conv2d inside a SampleScope: same values and gradients as without") {
  const int64_t N = 3, H = 5, W = 4, C = 3, Co = 4;
  const Tensor x0 = random_tensor({N, H, W, C}, 1, -1, 1, DType::F32), w0 = random_tensor({3, 3, C, Co}, 2, -1, 1, DType::F32);
  const Tensor g0 = Tensor::full({Co}, 1.0), b0 = Tensor::zeros({Co});
  auto run = [&](bool scoped, Tensor* dx, Tensor* dw, Tensor* dgamma) {
    Var x(x0.clone(), true), w(w0.clone(), true), gamma(g0.clone(), true), beta(b0.clone(), true);
    Var y;
    {
      std::optional<SampleScope> scope;
      if (scoped) scope.emplace(SampleBatch{&ProcessGroup::world(), N, {0, N}});
      y = batch_norm_train(conv2d(x, w), gamma, beta, Tensor(), Tensor());
    }
    backward(sum(mul(y, constant(random_tensor(y.shape(), 3, -1, 1, DType::F32)))));
    *dx = x.grad().clone(), *dw = w.grad().clone(), *dgamma = gamma.grad().clone();
    return y.value().clone();
  };
  Tensor dx[2], dw[2], dg[2];
  const Tensor y_plain = run(false, &dx[0], &dw[0], &dg[0]);
  const Tensor y_scoped = run(true, &dx[1], &dw[1], &dg[1]);
  CHECK(max_abs_diff(y_plain, y_scoped) < 1e-5);
  CHECK(max_abs_diff(dx[0], dx[1]) < 1e-4);
  CHECK(max_abs_diff(dw[0], dw[1]) < 1e-3);
  CHECK(max_abs_diff(dg[0], dg[1]) < 1e-4);
}

TEST_CASE("conv2d_upsampled inside a SampleScope: same values and gradients as without") {
  const int64_t N = 3, h = 4, w = 5, C = 6, Co = 7;
  const Tensor x0 = random_tensor({N, h, w, C}, 11, -1, 1, DType::F32), w0 = random_tensor({3, 3, C, Co}, 12, -1, 1, DType::F32);
  const Tensor probe = random_tensor({N, 2 * h, 2 * w, Co}, 13, -1, 1, DType::F32);
  auto run = [&](bool scoped, Tensor* dx, Tensor* dw) {
    Var x(x0.clone(), true), wv(w0.clone(), true);
    Var y;
    {
      std::optional<SampleScope> scope;
      if (scoped) scope.emplace(SampleBatch{&ProcessGroup::world(), N, {0, N}});
      y = conv2d_upsampled(x, wv, ConvActivation::leaky(0.2));
    }
    backward(sum(mul(y, constant(probe))));
    *dx = x.grad().clone(), *dw = wv.grad().clone();
    return y.value().clone();
  };
  Tensor dx[2], dw[2];
  const Tensor y_plain = run(false, &dx[0], &dw[0]);
  const Tensor y_scoped = run(true, &dx[1], &dw[1]);
  CHECK(max_abs_diff(y_plain, y_scoped) == 0);
  CHECK(max_abs_diff(dx[0], dx[1]) == 0);
  CHECK(max_abs_diff(dw[0], dw[1]) < 1e-4);
}

TEST_CASE("batch_norm_train inside a SampleScope: gradient check in double") {
  const int64_t N = 2, H = 3, W = 2, C = 2;
  const Tensor probe = random_tensor({N, H, W, C}, 8);
  auto f = [&](const std::vector<Var>& in) {
    SampleScope scope(SampleBatch{&ProcessGroup::world(), N, {0, N}});
    return sum(mul(batch_norm_train(in[0], in[1], in[2], Tensor(), Tensor()), constant(probe)));
  };
  const GradcheckResult r = gradcheck(f, {random_tensor({N, H, W, C}, 5), random_tensor({C}, 6), random_tensor({C}, 7)});
  CHECK_MESSAGE(r.ok(), r.worst);
}
