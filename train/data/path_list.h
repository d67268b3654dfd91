#pragma once
// Path lists (reference-spec §6.1): plain text, one path per line; reading stops at the first empty
// line; all lists of one split are index-aligned. Relative paths are resolved against a root folder
// (empty root = the current directory, as the reference's repo-root-relative lists expect).
#include <cstddef>
#include <string>
#include <vector>

namespace mondi::data {

struct PathList {
  std::string file;                // the list file, as given
  std::vector<std::string> paths;  // entry i comes from line i + 1 of `file`, resolved against the root
  std::size_t size() const { return paths.size(); }
  bool empty() const { return paths.empty(); }
  // "<file>:<line>" for entry i, for error messages.
  std::string where(std::size_t i) const;
};

// Throws std::runtime_error naming the file when it cannot be read or holds no entries.
PathList read_path_list(const std::string& list_file, const std::string& root = "");
// Writes one path per line through a temporary file and a rename.
void write_path_list(const std::string& list_file, const std::vector<std::string>& paths);
// `p` if it is absolute or root is empty, else root/p.
std::string resolve_path(const std::string& root, const std::string& p);
// Throws std::runtime_error naming both lists, their lengths and the first unmatched line.
void check_aligned(const PathList& reference, const PathList& other);

}  // namespace mondi::data
