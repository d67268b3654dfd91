#pragma once
// The checked reader layer under every file format the project reads (PNG, .npy, checkpoints,
// intrinsics, poses, path lists). Rules, stated once:
//   - a file is read whole into memory after checking that it is a regular file no larger than a
//     stated maximum, so a size field can always be compared with the bytes that really exist;
//   - every size taken from a file goes through ByteReader::need / checked_mul / checked_numel,
//     which cannot wrap around, and is compared with a stated maximum before anything is allocated;
//   - every failure is a FormatError whose message starts with "<file>: ".
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace mondi {

// A damaged, hostile or unreadable input file. what() names the file.
class FormatError : public std::runtime_error {
 public:
  FormatError(const std::string& path, const std::string& what) : std::runtime_error(path + ": " + what) {}
};

// The whole file `path` (`kind` names the format in messages: "png", "npy", ...). Fails on a missing
// file, a folder, a device or fifo, a read error, or a file larger than max_bytes.
std::string read_file_bytes(const std::string& path, uint64_t max_bytes, const char* kind);

// a·b, or false when it does not fit in uint64.
inline bool checked_mul(uint64_t a, uint64_t b, uint64_t* out) { return !__builtin_mul_overflow(a, b, out); }
// ∏ dims, each ≥ 0, or a FormatError when the product exceeds max_numel (no wrap-around).
uint64_t checked_numel(const std::vector<int64_t>& dims, uint64_t max_numel, const std::string& path,
                       const std::string& what);

// Cursor over bytes read from `path`; every read checks the remaining length first.
class ByteReader {
 public:
  ByteReader(std::string_view bytes, std::string path) : b_(bytes), path_(std::move(path)) {}
  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return b_.size() - pos_; }
  const std::string& path() const { return path_; }
  // Throws "truncated while reading <what>" unless n more bytes exist.
  void need(uint64_t n, const std::string& what) const;
  const char* take(uint64_t n, const std::string& what);  // need(n), then advance; returns the start
  template <class T> T le(const std::string& what) {      // little-endian POD
    T v;
    __builtin_memcpy(&v, take(sizeof(T), what), sizeof(T));
    return v;
  }
  uint32_t be32(const std::string& what);
  [[noreturn]] void fail(const std::string& what) const { throw FormatError(path_, what); }

 private:
  std::string_view b_;
  std::string path_;
  std::size_t pos_ = 0;
};

// Whitespace-separated finite decimal numbers of a small text file (at most max_count of them).
std::vector<double> read_number_file(const std::string& path, std::size_t max_count);

}  // namespace mondi
