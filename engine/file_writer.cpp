#include "engine/file_writer.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <thread>

namespace mondi {
namespace fs = std::filesystem;
namespace {

constexpr const char* kTempMarker = ".mondi-tmp-";

std::runtime_error write_error(const std::string& path, const std::string& what, int err = 0) {
  return std::runtime_error(path + ": " + what + (err ? std::string(" (") + std::strerror(err) + ")" : ""));
}

const std::string& host_name() {
  static const std::string h = [] {
    char buf[256] = {};
    if (::gethostname(buf, sizeof buf - 1) != 0 || !buf[0]) return std::string("host");
    std::string s(buf);
    for (char& c : s)
      if (c == '-' || c == '/') c = '_';  // '-' separates the fields of a temporary's name
    return s;
  }();
  return h;
}

// Fault injection for the kill-9 tests: MONDI_TEST_KILL_IN_WRITE=<n> raises SIGKILL half-way through
// the n-th durable write of this process (n counts from 1), leaving a half-written temporary behind
// exactly as a crash would.
bool kill_now_for_test() {
  static const long target = [] {
    const char* v = std::getenv("MONDI_TEST_KILL_IN_WRITE");
    return v ? std::strtol(v, nullptr, 10) : 0L;
  }();
  static std::atomic<long> count{0};
  return target > 0 && ++count == target;
}

// Writes the pieces one after another; with inject_kill, raises SIGKILL once half of all their bytes are out.
void write_all(int fd, std::span<const std::string_view> pieces, const std::string& path, bool inject_kill) {
  std::size_t total = 0, done = 0;
  for (std::string_view v : pieces) total += v.size();
  const std::size_t kill_at = inject_kill ? total / 2 : SIZE_MAX;
  for (std::string_view v : pieces) {
    std::size_t off = 0;
    while (off < v.size()) {
      std::size_t chunk = std::min<std::size_t>(v.size() - off, std::size_t(1) << 26);
      if (done < kill_at) chunk = std::min(chunk, kill_at - done);
      ssize_t k = ::write(fd, v.data() + off, chunk);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) throw write_error(path, "write failed", k < 0 ? errno : ENOSPC);
      off += std::size_t(k);
      done += std::size_t(k);
      if (done == kill_at) ::raise(SIGKILL);
    }
  }
}

}  // namespace

bool is_temp_name(const std::string& filename) { return filename.find(kTempMarker) != std::string::npos; }

void check_output_target(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw write_error(path, "cannot inspect the output path", errno);
  }
  if (S_ISLNK(st.st_mode)) {  // follow it: a link to a regular file may be replaced by the new file
    if (::stat(path.c_str(), &st) != 0) return;  // dangling link: the rename replaces the link
  }
  if (S_ISDIR(st.st_mode)) throw write_error(path, "the output path is a folder");
  if (!S_ISREG(st.st_mode)) throw write_error(path, "the output path exists and is not a regular file (device, fifo or socket); refusing to replace it");
}

void write_file_atomic(const std::string& path, std::string_view bytes, WriteOptions opt) {
  write_file_atomic(path, std::span<const std::string_view>(&bytes, 1), opt);
}

void write_file_atomic(const std::string& path, std::span<const std::string_view> pieces, WriteOptions opt) {
  if (path.empty()) throw std::invalid_argument("write_file_atomic: empty path");
  check_output_target(path);
  const fs::path target(path);
  if (opt.make_parents && target.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(target.parent_path(), ec);
    if (ec) throw write_error(path, "cannot create folder " + target.parent_path().string() + ": " + ec.message());
  }
  static std::atomic<uint64_t> counter{0};
  const std::string tmp = path + kTempMarker + host_name() + "-" + std::to_string(::getpid()) + "-" +
                          std::to_string(counter++);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw write_error(path, "cannot create temporary file " + tmp, errno);
  // The temporary is flock()ed for as long as it exists: `held` shares the lock and stays open until
  // the rename, so remove_stale_temps() can tell a live writer from a dead one whatever its pid.
  // (Where the file system has no flock, the pid alone decides.)
  ::flock(fd, LOCK_EX);  // waits only while remove_stale_temps() probes this file (microseconds)
  const int held = ::dup(fd);
  auto abandon = [&] {
    ::unlink(tmp.c_str());
    if (held >= 0) ::close(held);
  };
  try {
    write_all(fd, pieces, path, opt.durable && kill_now_for_test());
    if (opt.durable && ::fsync(fd) != 0) throw write_error(path, "fsync failed", errno);
  } catch (...) {
    ::close(fd);
    abandon();
    throw;
  }
  if (::close(fd) != 0) {
    const int e = errno;
    abandon();
    throw write_error(path, "close failed", e);
  }
  // The target may have changed kind while we wrote; check again right before the rename.
  try {
    check_output_target(path);
  } catch (...) {
    abandon();
    throw;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    abandon();
    throw write_error(path, "cannot rename the temporary file over the target", e);
  }
  if (held >= 0) ::close(held);
}

namespace {

bool process_gone(long pid) { return ::kill(pid_t(pid), 0) != 0 && errno == ESRCH; }

// True when the temporary `path` of process `pid` belongs to a writer that is gone. A live writer holds
// its temporary's flock from a moment after creating it until the rename; a dead one holds nothing. The
// pid alone is not enough: pids are reused (a thread of any process can have it). A lock found free
// while the pid is in use is tried again a little later, past a writer's create-then-lock window.
bool writer_gone(const fs::path& path, long pid) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
  if (fd < 0) return false;
  bool gone = true;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      gone = errno == EWOULDBLOCK ? false : process_gone(pid);  // held, or no flock here: the pid decides
      break;
    }
    ::flock(fd, LOCK_UN);
    if (process_gone(pid)) break;
    if (attempt == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::close(fd);
  return gone;
}

}  // namespace

int remove_stale_temps(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir.empty() ? "." : dir, ec), end;
  if (ec) return 0;
  const std::string mine = std::string(kTempMarker) + host_name() + "-";
  int removed = 0;
  for (; it != end; it.increment(ec)) {
    if (ec) break;
    const std::string name = it->path().filename().string();
    const auto at = name.rfind(mine);
    if (at == std::string::npos) continue;
    // "<pid>-<n>" follows the host.
    const char* p = name.c_str() + at + mine.size();
    char* e = nullptr;
    const long pid = std::strtol(p, &e, 10);
    if (e == p || *e != '-' || pid <= 0) continue;
    if (!writer_gone(it->path(), pid)) continue;
    if (fs::remove(it->path(), ec)) ++removed;
  }
  return removed;
}

LogFile::LogFile(const std::string& path, const std::string& header) : path_(path) {
  check_output_target(path);
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0644);  // read: the header check
  if (fd_ < 0) throw write_error(path, "cannot open log for appending", errno);
  struct stat st {};
  if (::fstat(fd_, &st) != 0) throw write_error(path, "cannot inspect log", errno);
  if (st.st_size == 0 && !header.empty()) {
    append_line(header);
  } else if (!header.empty()) {
    // Rows are only ever appended under the header they were written with: a log from another
    // version or another set of columns (say, more teachers) is refused, not silently mixed.
    std::string first(header.size() + 1, '\0');
    const ssize_t n = ::pread(fd_, first.data(), first.size(), 0);
    first.resize(n > 0 ? std::size_t(n) : 0);
    if (first != header + "\n") {
      ::close(fd_);
      fd_ = -1;
      const std::size_t eol = first.find('\n');
      const std::string old = eol == std::string::npos ? first + "..." : first.substr(0, eol);
      throw std::runtime_error(path + ": its columns (" + old + ") are not the ones this run logs (" + header +
                               "); move the file aside or write to another folder");
    }
  }
}

LogFile::LogFile(LogFile&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) { o.fd_ = -1; }
LogFile& LogFile::operator=(LogFile&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}
LogFile::~LogFile() {
  if (fd_ >= 0) ::close(fd_);
}

void LogFile::append_line(std::string_view line) {
  if (fd_ < 0) throw std::logic_error("LogFile: append to a closed log");
  std::string s(line);
  s += '\n';
  // O_APPEND with one write per line: a crash leaves at most one partial last line.
  const std::string_view piece = s;
  write_all(fd_, std::span<const std::string_view>(&piece, 1), path_, false);
}

void trim_csv_log(const std::string& path, int64_t max_step) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  if (!fs::is_regular_file(path, ec)) throw write_error(path, "log is not a regular file");
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw write_error(path, "cannot read log", errno);
  std::string text;
  char buf[1 << 16];
  std::size_t k;
  while ((k = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, k);
  const bool bad = std::ferror(f);
  std::fclose(f);
  if (bad) throw write_error(path, "read error");
  std::string out;
  std::size_t i = 0;
  bool header = true;
  while (i < text.size()) {
    std::size_t j = text.find('\n', i);
    if (j == std::string::npos) break;  // a partial last line (crash mid-append) is dropped
    const std::string row = text.substr(i, j - i);
    i = j + 1;
    if (header) {
      out += row + '\n';
      header = false;
      continue;
    }
    char* e = nullptr;
    const long long step = std::strtoll(row.c_str(), &e, 10);
    if (e != row.c_str() && (*e == ',' || *e == '\0') && step <= max_step) out += row + '\n';
  }
  write_file_atomic(path, out, {.durable = true});
}

}  // namespace mondi
