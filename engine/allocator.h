#pragma once
// A caching allocator for tensor storage: 64-byte aligned blocks, kept on per-size free lists and
// reused. A training step therefore touches fresh pages only during its first iteration (a first
// touch of a 4 KiB page costs ~9 us on these machines; large blocks use transparent huge pages, see
// allocator.cpp). pool_trim_window() returns to the system what the last window (a training step)
// did not need, so a long run does not hold the peak of a validation or of its first steps.
#include <cstddef>
#include <cstdint>

namespace mondi {

constexpr std::size_t kAlign = 64;

void* pool_alloc(std::size_t bytes);           // aligned to kAlign, uninitialised
void pool_free(void* p, std::size_t bytes);    // returns the block to its free list
struct PoolStats {
  std::size_t bytes_live = 0, bytes_cached = 0, fresh_allocs = 0, reused_allocs = 0;
  std::size_t bytes_live_peak = 0;  // the most bytes live at once since the last pool_trim_window()
};
PoolStats pool_stats();
void pool_release_cached();  // frees every cached block (tests, end of program)
// Frees the cached blocks of each size class beyond the most the window since the previous call
// needed at once (peak live blocks − live blocks now), then starts a new window. Called once per
// training step: steady steps keep every block they reuse and fault in nothing; blocks only a
// validation, an evaluation or an unusual step used are freed. Returns the bytes freed.
std::size_t pool_trim_window();
// The process's resident set size in bytes, as /proc/self/statm reports it (0 where unavailable).
std::size_t resident_bytes();

}  // namespace mondi
