#pragma once
// Path lists: plain text, one path per line; all lists of one split are index-aligned (entry i of
// each list belongs to sample i). Relative paths are resolved against a root folder (empty root =
// the current directory, as the reference's repo-root-relative lists expect).
// One rule for every command that reads a list:
//   - leading and trailing blanks (space, tab, CR) of a line are trimmed;
//   - a line whose first non-blank character is '#' is a comment and is skipped;
//   - blank lines at the end of the file are ignored; a blank line with entries after it is an error
//     naming the line (the reference's reader stops there, which silently drops the rest).
#include <cstddef>
#include <string>
#include <vector>

namespace mondi::data {

struct PathList {
  std::string file;                // the list file, as given
  std::vector<std::string> paths;  // resolved against the root
  std::vector<std::size_t> lines;  // 1-based line of `file` that entry i comes from
  std::size_t size() const { return paths.size(); }
  bool empty() const { return paths.empty(); }
  // "<file>:<line>" for entry i, for error messages.
  std::string where(std::size_t i) const;
};

// Throws std::runtime_error naming the file (and line) when it cannot be read, breaks the rules above
// or holds no entries.
PathList read_path_list(const std::string& list_file, const std::string& root = "");
// Writes one path per line through a temporary file and a rename.
void write_path_list(const std::string& list_file, const std::vector<std::string>& paths);
// `p` if it is absolute or root is empty, else root/p.
std::string resolve_path(const std::string& root, const std::string& p);
// Throws std::runtime_error naming both lists, their lengths and the first unmatched line.
void check_aligned(const PathList& reference, const PathList& other);

}  // namespace mondi::data
