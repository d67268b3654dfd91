#include "engine/allocator.h"

#include <sys/mman.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <new>
#include <vector>

namespace mondi {
namespace {

// Size classes: exact multiples of 64 bytes below 64 KiB, else rounded up to 1/8 of the next power
// of two, so a slightly different shape still reuses a block.
std::size_t size_class(std::size_t bytes) {
  std::size_t b = (bytes + kAlign - 1) / kAlign * kAlign;
  if (b < (std::size_t(1) << 16)) return b == 0 ? kAlign : b;
  std::size_t p = std::size_t(1) << (63 - __builtin_clzll(b));
  std::size_t step = p / 8;
  return (b + step - 1) / step * step;
}

// Blocks of 8 MiB and more are 2 MiB-aligned whole huge pages and advised MADV_HUGEPAGE: the first
// touch then faults one 2 MiB page instead of 512 small ones (measured: the first batch-8 training
// step, 11–13 GB of tensors, went from 55 s to 17–26 s). Rounding the size up to 2 MiB wastes at most
// 1 MiB per block (size classes ≥ 8 MiB are multiples of 1 MiB).
constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kHugeFrom = std::size_t(8) << 20;

void* fresh_block(std::size_t c) {
  if (c < kHugeFrom) return std::aligned_alloc(kAlign, c);
  const std::size_t n = (c + kHugePage - 1) / kHugePage * kHugePage;
  void* p = std::aligned_alloc(kHugePage, n);
  if (p) madvise(p, n, MADV_HUGEPAGE);  // advisory: without THP support it changes nothing
  return p;
}

struct Pool {
  std::mutex mu;
  std::map<std::size_t, std::vector<void*>> free_lists;
  PoolStats stats;
};
Pool& pool() {
  static Pool* p = new Pool;  // leaked on purpose: outlives static tensors
  return *p;
}

}  // namespace

void* pool_alloc(std::size_t bytes) {
  std::size_t c = size_class(bytes);
  Pool& P = pool();
  {
    std::lock_guard<std::mutex> lk(P.mu);
    auto it = P.free_lists.find(c);
    if (it != P.free_lists.end() && !it->second.empty()) {
      void* p = it->second.back();
      it->second.pop_back();
      P.stats.bytes_cached -= c;
      P.stats.bytes_live += c;
      ++P.stats.reused_allocs;
      return p;
    }
    P.stats.bytes_live += c;
    ++P.stats.fresh_allocs;
  }
  void* p = fresh_block(c);
  if (!p) throw std::bad_alloc();
  return p;
}

void pool_free(void* p, std::size_t bytes) {
  if (!p) return;
  std::size_t c = size_class(bytes);
  Pool& P = pool();
  std::lock_guard<std::mutex> lk(P.mu);
  P.free_lists[c].push_back(p);
  P.stats.bytes_live -= c;
  P.stats.bytes_cached += c;
}

PoolStats pool_stats() {
  std::lock_guard<std::mutex> lk(pool().mu);
  return pool().stats;
}

void pool_release_cached() {
  Pool& P = pool();
  std::lock_guard<std::mutex> lk(P.mu);
  for (auto& [c, v] : P.free_lists)
    for (void* p : v) std::free(p);
  P.free_lists.clear();
  P.stats.bytes_cached = 0;
}

}  // namespace mondi
