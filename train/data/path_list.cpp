#include "train/data/path_list.h"

#include <filesystem>
#include <set>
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

namespace {

// Rule 2 and 3 of path_list.h: the list's folder or the nearest folder above it holding `first`.
void find_root(PathList& list, const std::string& first) {
  fs::path dir = fs::path(list.file).parent_path();
  if (dir.empty()) dir = ".";
  list.root = dir.string();
  list.root_rule = "the folder holding the list";
  if (first.empty()) return;
  std::error_code ec;
  const fs::path start = fs::absolute(dir, ec).lexically_normal();
  if (ec) return;
  int up = 0;
  for (fs::path d = start;; d = d.parent_path(), ++up) {
    if (fs::exists(d / first, ec)) {
      if (up > 0) {
        list.root = d.string();
        list.root_rule = "the nearest folder above the list that holds its first entry";
      }
      return;
    }
    if (d == d.parent_path()) return;
  }
}

}  // namespace

PathList read_path_list(const std::string& list_file, const std::string& root, Entries entries) {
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
    list.paths.push_back(line.substr(b, e - b + 1));
    list.lines.push_back(line_no);
  }
  if (list.paths.empty()) throw std::runtime_error("path list " + list_file + ": no entries");
  if (!root.empty()) {
    list.root = root;
    list.root_rule = "given by --root";
  } else {
    std::string first;
    for (const auto& p : list.paths)
      if (!fs::path(p).is_absolute()) {
        first = p;
        break;
      }
    find_root(list, first);
  }
  for (std::size_t i = 0; i < list.paths.size(); ++i) {
    const std::string entry = list.paths[i];
    list.paths[i] = resolve_path(list.root, entry);
    if (entries == Entries::MayBeMissing) continue;
    std::error_code ec;
    if (fs::exists(list.paths[i], ec)) continue;
    std::string msg = "path list " + list.where(i) + ": " + entry + " does not exist";
    if (!fs::path(entry).is_absolute()) {
      msg += " under the root " + list.root + " (" + list.root_rule + ")";
      msg += fs::exists(entry, ec) ? "; it exists relative to the current folder: pass --root ."
                                   : "; pass --root with the folder the list's paths are relative to";
    }
    throw std::runtime_error(msg);
  }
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

std::vector<std::string> frame_stems(const std::vector<std::string>& paths, const std::string& what) {
  if (paths.empty()) return {};
  std::vector<fs::path> abs;
  for (const auto& p : paths) abs.push_back(fs::absolute(p).lexically_normal());
  auto is_under = [](const fs::path& p, const fs::path& dir) {
    auto a = p.begin();
    for (auto b = dir.begin(); b != dir.end(); ++b, ++a)
      if (a == p.end() || *a != *b) return false;
    return true;
  };
  fs::path common = abs[0].parent_path();
  for (const auto& p : abs)
    while (!is_under(p, common)) common = common.parent_path();
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < abs.size(); ++i) {
    fs::path rel = abs[i].lexically_relative(common);
    rel.replace_extension();
    if (!seen.insert(rel.generic_string()).second)
      throw std::invalid_argument(what + ": " + paths[i] + " is listed twice (its outputs would overwrite each other)");
    out.push_back(rel.generic_string());
  }
  return out;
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
