#include "engine/best_fit_ranges.h"

#include <algorithm>
#include <iterator>
#include <stdexcept>

namespace mondi {

void BestFitRanges::insert_free(std::size_t off, std::size_t n) {
  by_offset_.emplace(off, n);
  by_length_.emplace(n, off);
  free_bytes_ += n;
}

void BestFitRanges::erase_free(std::map<std::size_t, std::size_t>::iterator it) {
  by_length_.erase({it->second, it->first});
  free_bytes_ -= it->second;
  by_offset_.erase(it);
}

std::size_t BestFitRanges::allocate(std::size_t n, std::size_t limit) {
  if (n == 0) throw std::invalid_argument("BestFitRanges::allocate: zero bytes");
  auto fit = by_length_.lower_bound({n, 0});
  std::size_t off;
  if (fit != by_length_.end()) {
    off = fit->second;
    const std::size_t len = fit->first;
    if (off + n > limit) return npos;
    erase_free(by_offset_.find(off));
    if (len > n) insert_free(off + n, len - n);
  } else {
    // Grow the top, starting at the free range that ends there, if there is one.
    off = top_;
    auto last = by_offset_.empty() ? by_offset_.end() : std::prev(by_offset_.end());
    if (last != by_offset_.end() && last->first + last->second == top_) off = last->first;
    if (n > limit || off > limit - n) return npos;
    if (off != top_) erase_free(last);
    top_ = off + n;
  }
  high_water_ = std::max(high_water_, off + n);
  return off;
}

void BestFitRanges::release(std::size_t off, std::size_t n) {
  if (n == 0 || off + n > top_) throw std::logic_error("BestFitRanges::release: not a block in use");
  auto next = by_offset_.lower_bound(off);
  if (next != by_offset_.end() && next->first < off + n) throw std::logic_error("BestFitRanges::release: range already free");
  if (next != by_offset_.begin()) {
    auto prev = std::prev(next);
    if (prev->first + prev->second > off) throw std::logic_error("BestFitRanges::release: range already free");
    if (prev->first + prev->second == off) {
      off = prev->first;
      n += prev->second;
      erase_free(prev);
    }
  }
  if (next != by_offset_.end() && next->first == off + n) {
    n += next->second;
    erase_free(next);
  }
  insert_free(off, n);
}

std::size_t BestFitRanges::live_end() const {
  if (by_offset_.empty()) return top_;
  const auto& last = *by_offset_.rbegin();
  return last.first + last.second == top_ ? last.first : top_;
}

std::size_t BestFitRanges::shrink_top(std::size_t end) {
  const std::size_t live = live_end();
  end = std::max(end, live);
  if (end >= top_) return 0;
  // [live, top_) is the one free range at the top; keep its part below `end`.
  auto last = std::prev(by_offset_.end());
  const std::size_t start = last->first;
  erase_free(last);
  if (end > start) insert_free(start, end - start);
  const std::size_t fell = top_ - end;
  top_ = end;
  high_water_ = std::min(high_water_, top_);
  return fell;
}

}  // namespace mondi
