#include "train/data/path_list.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

namespace mondi::data {
namespace fs = std::filesystem;

std::string PathList::where(std::size_t i) const { return file + ":" + std::to_string(i + 1); }

std::string resolve_path(const std::string& root, const std::string& p) {
  if (root.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(root) / p).string();
}

PathList read_path_list(const std::string& list_file, const std::string& root) {
  std::ifstream f(list_file);
  if (!f) {
    throw std::runtime_error("path list " + list_file + ": " +
                             (fs::exists(list_file) ? "cannot open file" : "file not found"));
  }
  PathList list;
  list.file = list_file;
  std::string line;
  while (std::getline(f, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
    if (line.empty()) break;
    auto b = line.find_first_not_of(" \t");
    auto e = line.find_last_not_of(" \t");
    if (b == std::string::npos) {
      throw std::runtime_error("path list " + list.where(list.paths.size()) + ": line holds only blanks");
    }
    list.paths.push_back(resolve_path(root, line.substr(b, e - b + 1)));
  }
  if (list.paths.empty()) throw std::runtime_error("path list " + list_file + ": no entries");
  return list;
}

void write_path_list(const std::string& list_file, const std::vector<std::string>& paths) {
  std::string tmp = list_file + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) throw std::runtime_error("path list " + list_file + ": cannot open for writing");
    for (const auto& p : paths) {
      if (p.empty() || p.find('\n') != std::string::npos)
        throw std::invalid_argument("path list " + list_file + ": empty or multi-line path");
      f << p << '\n';
    }
    if (!f) throw std::runtime_error("path list " + list_file + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, list_file, ec);
  if (ec) {
    fs::remove(tmp);
    throw std::runtime_error("path list " + list_file + ": cannot rename temporary file: " + ec.message());
  }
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
