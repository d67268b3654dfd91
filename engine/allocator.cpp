#include "engine/allocator.h"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <new>
#include <vector>

#include "engine/best_fit_ranges.h"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
#define MONDI_POISON(p, n) ASAN_POISON_MEMORY_REGION(p, n)
#define MONDI_UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION(p, n)
#else
#define MONDI_POISON(p, n) ((void)(p), (void)(n))
#define MONDI_UNPOISON(p, n) ((void)(p), (void)(n))
#endif

namespace mondi {
namespace {

// Two kinds of blocks.
//  - Below 64 KiB: size classes of exact multiples of 64 bytes, each with its own free list.
//  - From 64 KiB: laid out in one reserved region of address space by best fit (engine/best_fit_ranges.h),
//    so the bytes a step holds follow the most it has live at once, whatever the mix of sizes. The
//    region is committed (made readable and writable) in 2 MiB steps as its top grows, and advised
//    MADV_HUGEPAGE: a first touch then faults one 2 MiB page instead of 512 small ones (measured: the
//    first batch-8 training step, 11–13 GB of tensors, went from 55 s to 17–26 s with huge pages).
// Should the region not be available (no address space) or be full, a large block falls back to its
// own aligned allocation on a size-class list, rounded up to 1/8 of the next power of two.
constexpr std::size_t kArenaFrom = std::size_t(64) << 10;
constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kHugeFrom = std::size_t(8) << 20;  // fallback blocks this large are whole huge pages
#if defined(__SANITIZE_ADDRESS__)
constexpr std::size_t kRedzone = kAlign;  // poisoned bytes after each region block, so overruns are caught
#else
constexpr std::size_t kRedzone = 0;
#endif

std::size_t round_up(std::size_t n, std::size_t to) { return (n + to - 1) / to * to; }

std::size_t size_class(std::size_t bytes) {
  std::size_t b = round_up(bytes, kAlign);
  if (b < kArenaFrom) return b == 0 ? kAlign : b;
  std::size_t p = std::size_t(1) << (63 - __builtin_clzll(b));
  return round_up(b, p / 8);
}

// Bytes a region block of `bytes` takes.
std::size_t region_length(std::size_t bytes) { return round_up(bytes, kAlign) + kRedzone; }

struct ClassUse {
  std::size_t live = 0, peak = 0;  // blocks of this size class in use now, and at most since the window began
};

struct Region {
  char* base = nullptr;
  std::size_t reserved = 0, committed = 0;
  BestFitRanges ranges;
  std::size_t live = 0;  // bytes of the blocks in use
  bool tried = false;

  bool contains(const void* p) const {
    return base && static_cast<const char*>(p) >= base && static_cast<const char*>(p) < base + reserved;
  }
  // Address space for twice the machine's memory; it costs nothing until committed.
  void reserve() {
    tried = true;
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages <= 0 || page <= 0) return;
    const std::size_t want = round_up(std::size_t(pages) * std::size_t(page) * 2, kHugePage);
    void* p = mmap(nullptr, want + kHugePage, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED) return;
    char* aligned = reinterpret_cast<char*>(round_up(reinterpret_cast<std::uintptr_t>(p), kHugePage));
    base = aligned;
    reserved = want;
  }
  bool commit_to(std::size_t end) {
    if (end <= committed) return true;
    const std::size_t to = std::min(round_up(end, kHugePage), reserved);
    if (mprotect(base + committed, to - committed, PROT_READ | PROT_WRITE) != 0) return false;
    madvise(base + committed, to - committed, MADV_HUGEPAGE);  // advisory: without THP it changes nothing
    MONDI_POISON(base + committed, to - committed);
    committed = to;
    return true;
  }
  // Gives the pages from `end` (rounded up to a huge page) to the committed end back to the system.
  std::size_t decommit_from(std::size_t end) {
    const std::size_t from = round_up(end, kHugePage);
    if (from >= committed) return 0;
    const std::size_t n = committed - from;
    madvise(base + from, n, MADV_DONTNEED);
    mprotect(base + from, n, PROT_NONE);
    committed = from;
    return n;
  }
  // Lowers the top to max(keep, end of the highest live block), gives the pages above it back and starts
  // a new high-water window. Returns how many bytes the top fell.
  std::size_t trim_to(std::size_t keep) {
    const std::size_t lowered = ranges.shrink_top(keep);
    decommit_from(ranges.top());
    ranges.reset_high_water();
    return lowered;
  }
};

struct Pool {
  std::mutex mu;
  std::map<std::size_t, std::vector<void*>> free_lists;
  std::map<std::size_t, ClassUse> use;
  Region region;
  std::size_t list_cached = 0;  // bytes on the free lists
  PoolStats stats;
};

Pool& pool() {
  static Pool* p = new Pool;  // leaked on purpose: outlives static tensors
  return *p;
}

void note_live(Pool& P, std::size_t n) {
  P.stats.bytes_live += n;
  P.stats.bytes_live_peak = std::max(P.stats.bytes_live_peak, P.stats.bytes_live);
}

// A block from the region, or nullptr when the region cannot hold it. Called with the lock held.
void* region_alloc(Pool& P, std::size_t bytes) {
  Region& R = P.region;
  if (!R.tried) R.reserve();
  if (!R.base) return nullptr;
  const std::size_t n = region_length(bytes);
  const std::size_t top_before = R.ranges.top();
  const std::size_t off = R.ranges.allocate(n, R.reserved);
  if (off == BestFitRanges::npos) return nullptr;
  if (!R.commit_to(off + n)) {
    R.ranges.release(off, n);
    R.ranges.shrink_top(top_before);
    return nullptr;
  }
  R.live += n;
  note_live(P, n);
  ++(R.ranges.top() > top_before ? P.stats.fresh_allocs : P.stats.reused_allocs);
  MONDI_UNPOISON(R.base + off, bytes);
  return R.base + off;
}

}  // namespace

void* pool_alloc(std::size_t bytes) {
  Pool& P = pool();
  const std::size_t c = size_class(bytes);
  {
    std::lock_guard<std::mutex> lk(P.mu);
    if (c >= kArenaFrom)
      if (void* p = region_alloc(P, bytes)) return p;
    auto it = P.free_lists.find(c);
    ClassUse& u = P.use[c];
    u.peak = std::max(u.peak, ++u.live);
    note_live(P, c);
    if (it != P.free_lists.end() && !it->second.empty()) {
      void* p = it->second.back();
      it->second.pop_back();
      P.list_cached -= c;
      ++P.stats.reused_allocs;
      return p;
    }
    ++P.stats.fresh_allocs;
  }
  const bool huge = c >= kHugeFrom;
  void* p = std::aligned_alloc(huge ? kHugePage : kAlign, huge ? round_up(c, kHugePage) : c);
  if (p && huge) madvise(p, round_up(c, kHugePage), MADV_HUGEPAGE);
  if (!p) {
    std::lock_guard<std::mutex> lk(P.mu);
    --P.use[c].live;
    P.stats.bytes_live -= c;
    throw std::bad_alloc();
  }
  return p;
}

void pool_free(void* p, std::size_t bytes) {
  if (!p) return;
  Pool& P = pool();
  std::lock_guard<std::mutex> lk(P.mu);
  if (P.region.contains(p)) {
    const std::size_t n = region_length(bytes);
    P.region.ranges.release(std::size_t(static_cast<char*>(p) - P.region.base), n);
    P.region.live -= n;
    P.stats.bytes_live -= n;
    MONDI_POISON(p, n);
    return;
  }
  const std::size_t c = size_class(bytes);
  P.free_lists[c].push_back(p);
  P.list_cached += c;
  P.stats.bytes_live -= c;
  --P.use[c].live;
}

PoolStats pool_stats() {
  Pool& P = pool();
  std::lock_guard<std::mutex> lk(P.mu);
  PoolStats s = P.stats;
  s.bytes_cached = P.list_cached + (P.region.ranges.top() - P.region.live);
  return s;
}

void pool_release_cached() {
  Pool& P = pool();
  std::lock_guard<std::mutex> lk(P.mu);
  for (auto& [c, v] : P.free_lists)
    for (void* p : v) std::free(p);
  P.free_lists.clear();
  P.list_cached = 0;
  if (P.region.base) P.region.trim_to(0);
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
        P.list_cached -= c;
        freed += c;
      }
      u.peak = u.live;
    }
    if (P.region.base) {
      // The region keeps what the window reached at its highest; the rest of its top goes back.
      freed += P.region.trim_to(P.region.ranges.high_water());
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
