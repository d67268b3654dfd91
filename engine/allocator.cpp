#include "engine/allocator.h"

#include <malloc.h>
#include <sys/mman.h>

#include <unistd.h>

#include <cstdio>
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

struct ClassUse {
  std::size_t live = 0, peak = 0;  // blocks of this size class in use now, and at most since the window began
};

struct Pool {
  std::mutex mu;
  std::map<std::size_t, std::vector<void*>> free_lists;
  std::map<std::size_t, ClassUse> use;
  PoolStats stats;
};

void note_alloc(Pool& P, std::size_t c) {
  ClassUse& u = P.use[c];
  if (++u.live > u.peak) u.peak = u.live;
  if (P.stats.bytes_live > P.stats.bytes_live_peak) P.stats.bytes_live_peak = P.stats.bytes_live;
}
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
      note_alloc(P, c);
      return p;
    }
    P.stats.bytes_live += c;
    ++P.stats.fresh_allocs;
    note_alloc(P, c);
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
  --P.use[c].live;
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

std::size_t pool_trim_window() {
  Pool& P = pool();
  std::size_t freed = 0;
  {
    std::lock_guard<std::mutex> lk(P.mu);
    for (auto& [c, blocks] : P.free_lists) {
      ClassUse& u = P.use[c];
      const std::size_t keep = u.peak - u.live;  // blocks the window needed beyond those live now
      while (blocks.size() > keep) {
        std::free(blocks.back());
        blocks.pop_back();
        P.stats.bytes_cached -= c;
        freed += c;
      }
      u.peak = u.live;
    }
    P.stats.bytes_live_peak = P.stats.bytes_live;
  }
  if (freed) malloc_trim(0);  // hand freed heap pages back too, not only mmapped blocks
  return freed;
}

std::size_t resident_bytes() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long long size = 0, resident = 0;
  const int n = std::fscanf(f, "%llu %llu", &size, &resident);
  std::fclose(f);
  const long page = sysconf(_SC_PAGESIZE);
  return n == 2 && page > 0 ? std::size_t(resident) * std::size_t(page) : 0;
}

}  // namespace mondi
