#pragma once
// A caching allocator for tensor storage: 64-byte aligned blocks, kept on per-size free lists and
// reused, never returned to the OS while the process runs. A training step therefore touches fresh
// pages only during its first iteration (a first touch of a 4 KiB page costs ~9 us on these machines;
// large blocks use transparent huge pages, see allocator.cpp).
#include <cstddef>
#include <cstdint>

namespace mondi {

constexpr std::size_t kAlign = 64;

void* pool_alloc(std::size_t bytes);           // aligned to kAlign, uninitialised
void pool_free(void* p, std::size_t bytes);    // returns the block to its free list
struct PoolStats {
  std::size_t bytes_live = 0, bytes_cached = 0, fresh_allocs = 0, reused_allocs = 0;
};
PoolStats pool_stats();
void pool_release_cached();  // frees every cached block (tests, end of program)

}  // namespace mondi
