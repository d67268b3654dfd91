#pragma once
// The one output writer every command uses. Rules, stated once:
//   - a file is written to a temporary "<target>.mondi-tmp-<host>-<pid>-<n>" in the target's folder,
//     every write and the close are checked, and only a complete file is renamed over the target;
//   - the rename happens only over a regular file (or no file): a folder, device, fifo or socket at
//     the target is an error and is left alone;
//   - on any failure the temporary is removed and the target is untouched;
//   - temporaries left by a process that died (kill -9, power loss) are removed by
//     remove_stale_temps() when a command starts writing into that folder again. A writer holds an
//     flock on its temporary until the rename, so a dead writer is recognised even when its pid has
//     been reused by another process (the pid decides only where the file system has no flock).
// Logs that grow during a run (CSV) are appended through LogFile, whose every write is checked.
#include <cstdint>
#include <string>
#include <span>
#include <string_view>

namespace mondi {

struct WriteOptions {
  bool durable = false;      // fsync the file before the rename (checkpoints, logs rewritten on resume)
  bool make_parents = false;  // create the target's folder if missing (else a missing folder is an error)
};

// Writes `bytes` as `path` atomically (see above). Throws std::runtime_error naming `path`.
void write_file_atomic(const std::string& path, std::string_view bytes, WriteOptions opt = {});
// The same for a file made of several pieces, written in order without joining them in memory first.
void write_file_atomic(const std::string& path, std::span<const std::string_view> pieces, WriteOptions opt = {});

// Throws unless `path` is absent or a regular file (checked before a command starts long work).
void check_output_target(const std::string& path);

// Removes the temporaries of dead processes of this host in `dir` (not recursive). Returns how many.
int remove_stale_temps(const std::string& dir);

// True for a name written by write_file_atomic as a temporary.
bool is_temp_name(const std::string& filename);

// An append-only text log (CSV). The file is opened for appending; every append writes the whole
// line and checks it, so a full disk is an error naming the file, never a silent gap.
class LogFile {
 public:
  LogFile() = default;
  // Opens `path` for appending; writes `header` (plus a newline) first when the file is new or empty,
  // and throws (naming the file) when a non-empty file starts with another header.
  LogFile(const std::string& path, const std::string& header);
  LogFile(LogFile&& o) noexcept;
  LogFile& operator=(LogFile&& o) noexcept;
  LogFile(const LogFile&) = delete;
  LogFile& operator=(const LogFile&) = delete;
  ~LogFile();
  bool is_open() const { return fd_ >= 0; }
  void append_line(std::string_view line);  // adds the newline
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

// Keeps the header and the rows of a CSV log whose first column (an integer step) is ≤ max_step,
// rewriting it atomically; used on resume so replayed steps are not logged twice. No-op if absent.
void trim_csv_log(const std::string& path, int64_t max_step);

}  // namespace mondi
