#include "engine/file_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace mondi {

std::string read_file_bytes(const std::string& path, uint64_t max_bytes, const char* kind) {
  const std::string who = std::string(kind) + ": " + path;
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    const int e = errno;
    throw FormatError(who, e == ENOENT ? "file not found" : std::string("cannot open file (") + std::strerror(e) + ")");
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw FormatError(who, S_ISDIR(st.st_mode) ? "is a folder, not a file" : "is not a regular file");
  }
  if (uint64_t(st.st_size) > max_bytes) {
    ::close(fd);
    throw FormatError(who, "file has " + std::to_string(st.st_size) + " bytes, more than the " +
                               std::to_string(max_bytes) + " this reader accepts");
  }
  std::string buf(std::size_t(st.st_size), '\0');
  std::size_t got = 0;
  while (got < buf.size()) {
    ssize_t k = ::read(fd, buf.data() + got, buf.size() - got);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) {
      const int e = k < 0 ? errno : 0;
      ::close(fd);
      throw FormatError(who, k == 0 ? "file shrank while being read" : std::string("read error (") + std::strerror(e) + ")");
    }
    got += std::size_t(k);
  }
  ::close(fd);
  return buf;
}

uint64_t checked_numel(const std::vector<int64_t>& dims, uint64_t max_numel, const std::string& path,
                       const std::string& what) {
  uint64_t n = 1;
  for (int64_t d : dims) {
    if (d < 0) throw FormatError(path, what + ": negative dimension " + std::to_string(d));
    if (!checked_mul(n, uint64_t(d), &n) || n > max_numel)
      throw FormatError(path, what + ": too many elements (more than " + std::to_string(max_numel) + ")");
  }
  return n;
}

void ByteReader::need(uint64_t n, const std::string& what) const {
  if (n > remaining())
    throw FormatError(path_, "truncated while reading " + what + " (needs " + std::to_string(n) + " bytes, " +
                                 std::to_string(remaining()) + " left of " + std::to_string(b_.size()) + ")");
}

const char* ByteReader::take(uint64_t n, const std::string& what) {
  need(n, what);
  const char* p = b_.data() + pos_;
  pos_ += std::size_t(n);
  return p;
}

uint32_t ByteReader::be32(const std::string& what) {
  const auto* p = reinterpret_cast<const unsigned char*>(take(4, what));
  return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
}

std::vector<double> read_number_file(const std::string& path, std::size_t max_count) {
  // A number is at most a few dozen characters, so the file size bound follows from max_count.
  const std::string text = read_file_bytes(path, 64 * uint64_t(max_count) + 4096, "text");
  std::vector<double> v;
  std::size_t i = 0;
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; };
  while (i < text.size()) {
    while (i < text.size() && is_space(text[i])) ++i;
    if (i == text.size()) break;
    std::size_t j = i;
    while (j < text.size() && !is_space(text[j])) ++j;
    const std::string tok = text.substr(i, j - i);
    if (tok.find('\0') != std::string::npos) throw FormatError(path, "binary data in a text file");
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(tok.c_str(), &end);
    if (end != tok.c_str() + tok.size() || tok.size() > 64)
      throw FormatError(path, "not a number: '" + tok.substr(0, 40) + "'");
    if (!std::isfinite(x)) throw FormatError(path, "non-finite number '" + tok + "'");
    if (v.size() == max_count) throw FormatError(path, "more than " + std::to_string(max_count) + " numbers");
    v.push_back(x);
    i = j;
  }
  return v;
}

}  // namespace mondi
