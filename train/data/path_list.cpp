#include "train/data/path_list.h"

#include <filesystem>
#include <stdexcept>

#include "engine/file_reader.h"
#include "engine/file_writer.h"

namespace mondi::data {
namespace fs = std::filesystem;

constexpr uint64_t kMaxListBytes = uint64_t(1) << 30;

std::string PathList::where(std::size_t i) const {
  return file + ":" + std::to_string(i < lines.size() ? lines[i] : i + 1);
}

std::string resolve_path(const std::string& root, const std::string& p) {
  if (root.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(root) / p).string();
}

PathList read_path_list(const std::string& list_file, const std::string& root) {
  const std::string text = read_file_bytes(list_file, kMaxListBytes, "path list");
  if (text.find('\0') != std::string::npos)
    throw std::runtime_error("path list " + list_file + ": holds binary data (NUL byte), not text");
  PathList list;
  list.file = list_file;
  std::size_t blank_line = 0;  // first blank line not yet followed by an entry (0 = none)
  std::size_t line_no = 0;
  for (std::size_t i = 0; i < text.size();) {
    std::size_t j = text.find('\n', i);
    if (j == std::string::npos) j = text.size();
    std::string line = text.substr(i, j - i);
    i = j + 1;
    ++line_no;
    const auto b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos) {
      if (!blank_line) blank_line = line_no;
      continue;
    }
    if (line[b] == '#') continue;
    if (blank_line)
      throw std::runtime_error("path list " + list_file + ":" + std::to_string(blank_line) +
                               ": blank line inside the list (entries follow at line " + std::to_string(line_no) +
                               "); remove it, or start comments with '#'");
    const auto e = line.find_last_not_of(" \t\r");
    list.paths.push_back(resolve_path(root, line.substr(b, e - b + 1)));
    list.lines.push_back(line_no);
  }
  if (list.paths.empty()) throw std::runtime_error("path list " + list_file + ": no entries");
  return list;
}

void write_path_list(const std::string& list_file, const std::vector<std::string>& paths) {
  std::string text;
  for (const auto& p : paths) {
    if (p.empty() || p.find_first_of("\n\r") != std::string::npos || p.front() == '#' ||
        p.find_first_not_of(" \t") != 0 || p.back() == ' ' || p.back() == '\t')
      throw std::invalid_argument("path list " + list_file + ": path '" + p +
                                  "' cannot be written to a list (empty, multi-line, '#'-led or blank-padded)");
    text += p + '\n';
  }
  write_file_atomic(list_file, text);
}

void check_aligned(const PathList& reference, const PathList& other) {
  if (reference.size() == other.size()) return;
  const PathList& longer = reference.size() > other.size() ? reference : other;
  std::size_t first = std::min(reference.size(), other.size());
  throw std::runtime_error("path lists of unequal length: " + other.file + " has " + std::to_string(other.size()) +
                           " entries, " + reference.file + " has " + std::to_string(reference.size()) +
                           " (first unmatched entry: " + longer.where(first) + ")");
}

}  // namespace mondi::data
