#include "engine/sample_tree.h"

#include <algorithm>
#include <functional>
#include <string>

namespace mondi {

int64_t tree_split(int64_t a, int64_t b) {
  if (b - a < 2) throw std::invalid_argument("tree_split: node [" + std::to_string(a) + ", " + std::to_string(b) +
                                             ") has no children");
  int64_t h = 1;
  while (2 * h < b - a) h *= 2;
  return a + h;
}

SampleRange rank_slice(int64_t batch, int n_ranks, int rank) {
  if (n_ranks < 1 || rank < 0 || rank >= n_ranks || batch < 0)
    throw std::invalid_argument("rank_slice: rank " + std::to_string(rank) + " of " + std::to_string(n_ranks) +
                                ", batch " + std::to_string(batch));
  return {batch * rank / n_ranks, batch * (rank + 1) / n_ranks};
}

namespace {

bool is_tree_node(int64_t batch, int64_t a, int64_t b) {
  int64_t lo = 0, hi = batch;
  while (true) {
    if (lo == a && hi == b) return true;
    if (hi - lo < 2) return false;
    const int64_t m = tree_split(lo, hi);
    if (b <= m) {
      hi = m;
    } else if (a >= m) {
      lo = m;
    } else {
      return false;
    }
  }
}

int owner_of(int64_t batch, int n_ranks, int64_t sample) {
  // The last rank whose slice starts at or before `sample` and is not empty.
  for (int r = n_ranks - 1; r >= 0; --r) {
    const SampleRange s = rank_slice(batch, n_ranks, r);
    if (s.lo <= sample && sample < s.hi) return r;
  }
  throw std::logic_error("owner_of: sample outside the batch");
}

}  // namespace

std::vector<SampleRange> frontier_of(int64_t batch, SampleRange slice) {
  std::vector<SampleRange> out;
  if (slice.size() <= 0) return out;
  std::function<void(int64_t, int64_t)> visit = [&](int64_t a, int64_t b) {
    if (b <= slice.lo || a >= slice.hi) return;
    if (slice.lo <= a && b <= slice.hi) {
      out.push_back({a, b});
      return;
    }
    const int64_t m = tree_split(a, b);
    visit(a, m);
    visit(m, b);
  };
  visit(0, batch);
  return out;
}

std::vector<TreeMerge> cross_slice_merges(int64_t batch, int n_ranks) {
  std::vector<TreeMerge> out;
  if (batch <= 0) return out;
  std::function<void(int64_t, int64_t)> visit = [&](int64_t a, int64_t b) {
    const int first = owner_of(batch, n_ranks, a);
    if (first == owner_of(batch, n_ranks, b - 1)) return;  // inside one slice: a frontier node
    const int64_t m = tree_split(a, b);
    visit(a, m);
    visit(m, b);
    out.push_back({a, m, b, first, owner_of(batch, n_ranks, m)});
  };
  visit(0, batch);
  return out;
}

namespace {

// dst[i] += src[i]: elementwise, so any split over threads gives the same bits.
template <class T>
void add_into(T* dst, const T* src, int64_t n) {
#pragma omp parallel for schedule(static) if (n > (1 << 16))
  for (int64_t i = 0; i < n; ++i) dst[i] += src[i];
}

}  // namespace

template <class T>
TreeSum<T>::TreeSum(int64_t batch, SampleRange slice, int64_t length) : batch_(0), length_(length), next_(0) {
  if (length < 0) throw std::invalid_argument("TreeSum: negative length");
  reset(batch, slice);
}

template <class T>
void TreeSum<T>::reset(int64_t batch, SampleRange slice) {
  if (batch < 0 || slice.lo < 0 || slice.hi < slice.lo || slice.hi > batch)
    throw std::invalid_argument("TreeSum: slice [" + std::to_string(slice.lo) + ", " + std::to_string(slice.hi) +
                                ") of a batch of " + std::to_string(batch));
  for (Node& n : stack_) spare_.push_back(std::move(n.value));
  stack_.clear();
  batch_ = batch, slice_ = slice, next_ = slice.lo;
}

template <class T>
void TreeSum<T>::merge_top() {
  while (stack_.size() >= 2) {
    Node& left = stack_[stack_.size() - 2];
    Node& right = stack_.back();
    if (!is_tree_node(batch_, left.range.lo, right.range.hi)) break;
    add_into(left.value.data(), right.value.data(), length_);
    left.range.hi = right.range.hi;
    spare_.push_back(std::move(right.value));
    stack_.pop_back();
  }
}

template <class T>
void TreeSum<T>::add(int64_t sample, const T* partial) {
  if (sample != next_ || sample >= slice_.hi)
    throw std::logic_error("TreeSum::add: sample " + std::to_string(sample) + " out of order (expected " +
                           std::to_string(next_) + ")");
  ++next_;
  if (!stack_.empty() && is_tree_node(batch_, stack_.back().range.lo, sample + 1)) {
    // The leaf is the right child of a node whose left child is complete: add it there directly.
    add_into(stack_.back().value.data(), partial, length_);
    stack_.back().range.hi = sample + 1;
    merge_top();
    return;
  }
  Node leaf;
  if (!spare_.empty()) {
    leaf.value = std::move(spare_.back());
    spare_.pop_back();
  }
  leaf.range = {sample, sample + 1};
  leaf.value.resize(std::size_t(length_));
  std::copy(partial, partial + length_, leaf.value.begin());
  stack_.push_back(std::move(leaf));
}

template <class T>
std::vector<FrontierNode<T>> TreeSum<T>::frontier() {
  if (!complete()) throw std::logic_error("TreeSum::frontier: samples missing");
  std::vector<FrontierNode<T>> f;
  for (Node& n : stack_) f.push_back({n.range, n.value.data()});
  return f;
}

template <class T>
std::vector<FrontierNode<T>> fold_in_place(int64_t batch, SampleRange slice, T* parts, int64_t length) {
  std::function<void(int64_t, int64_t)> fold = [&](int64_t a, int64_t b) {
    if (b - a < 2) return;
    const int64_t m = tree_split(a, b);
    fold(a, m);
    fold(m, b);
    add_into(parts + (a - slice.lo) * length, parts + (m - slice.lo) * length, length);
  };
  std::vector<FrontierNode<T>> f;
  for (const SampleRange& n : frontier_of(batch, slice)) {
    fold(n.lo, n.hi);
    f.push_back({n, parts + (n.lo - slice.lo) * length});
  }
  return f;
}

template <class T>
std::vector<T> tree_sum_reference(const std::vector<std::vector<T>>& leaves) {
  std::function<std::vector<T>(int64_t, int64_t)> value = [&](int64_t a, int64_t b) {
    if (b - a == 1) return leaves[std::size_t(a)];
    const int64_t m = tree_split(a, b);
    std::vector<T> l = value(a, m);
    const std::vector<T> r = value(m, b);
    for (std::size_t i = 0; i < l.size(); ++i) l[i] += r[i];
    return l;
  };
  if (leaves.empty()) return {};
  return value(0, int64_t(leaves.size()));
}

template class TreeSum<float>;
template class TreeSum<double>;
template std::vector<FrontierNode<float>> fold_in_place(int64_t, SampleRange, float*, int64_t);
template std::vector<FrontierNode<double>> fold_in_place(int64_t, SampleRange, double*, int64_t);
template std::vector<float> tree_sum_reference(const std::vector<std::vector<float>>&);
template std::vector<double> tree_sum_reference(const std::vector<std::vector<double>>&);

}  // namespace mondi
