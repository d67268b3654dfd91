#pragma once
// Bookkeeping of one growing address range [0, top): which sub-ranges are free, which block a request
// of n bytes gets. The tensor pool (engine/allocator.cpp) lays its large blocks out in one reserved
// region with it, so memory freed by one size can serve another, and what a training step holds is
// close to the most bytes it has live at once (with one free list per size, each size kept its own
// peak: at batch 1, 448x576, 1520 MiB held for 1097 MiB live).
//
// Best fit: a request takes the smallest free range that holds it (the lowest such offset on ties),
// splitting off the rest; with none, the top grows (absorbing a free range that ends at the top).
// Freed ranges merge with free neighbours. Everything is a pure function of the call sequence.
#include <cstddef>
#include <map>
#include <set>
#include <utility>

namespace mondi {

class BestFitRanges {
 public:
  static constexpr std::size_t npos = ~std::size_t(0);

  // Offset of a new block of n > 0 bytes, or npos when it would have to end beyond `limit`.
  std::size_t allocate(std::size_t n, std::size_t limit = npos);
  // Returns [off, off + n), a block allocate() handed out.
  void release(std::size_t off, std::size_t n);

  std::size_t top() const { return top_; }
  // End of the highest block in use (0 when none is).
  std::size_t live_end() const;
  // The highest block end since the last reset_high_water(), which starts it at live_end().
  std::size_t high_water() const { return high_water_; }
  void reset_high_water() { high_water_ = live_end(); }
  // Lowers the top to max(end, live_end()); returns how many bytes the top fell.
  std::size_t shrink_top(std::size_t end);
  std::size_t free_bytes() const { return free_bytes_; }
  std::size_t free_ranges() const { return by_offset_.size(); }

 private:
  void insert_free(std::size_t off, std::size_t n);
  void erase_free(std::map<std::size_t, std::size_t>::iterator it);

  std::map<std::size_t, std::size_t> by_offset_;            // free ranges: offset -> length
  std::set<std::pair<std::size_t, std::size_t>> by_length_;  // the same, as (length, offset)
  std::size_t top_ = 0, high_water_ = 0, free_bytes_ = 0;
};

}  // namespace mondi
