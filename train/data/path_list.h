#pragma once
// Path lists: plain text, one path per line; all lists of one split are index-aligned (entry i of
// each list belongs to sample i). Relative entries are relative to a dataset root, found the same
// way by every command:
//   1. the folder given with --root, if any;
//   2. else the folder that holds the list, or the nearest folder above it in which the list's first
//      relative entry exists (so lists kept beside their data, as import-rgbd and simulate-sparse write
//      them, and the reference layout's training/void/*.txt, relative to the folder two levels up, both
//      resolve without a flag);
//   3. else the folder that holds the list.
// Every entry must exist; a missing one is an error naming the list, its line, the root and how the
// root was chosen (with a hint when the entry exists relative to the current folder instead).
// The line rules, also the same for every command:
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
  std::string root;                // the folder relative entries were resolved against
  std::string root_rule;           // how it was chosen, for messages ("given by --root", ...)
  std::vector<std::string> paths;  // resolved against the root
  std::vector<std::size_t> lines;  // 1-based line of `file` that entry i comes from
  std::size_t size() const { return paths.size(); }
  bool empty() const { return paths.empty(); }
  // "<file>:<line>" for entry i, for error messages.
  std::string where(std::size_t i) const;
};

// The --help text of every command's --root flag.
inline constexpr const char* kRootFlagHelp =
    "dataset root that relative list entries resolve against (default: the folder holding each list, or the "
    "nearest folder above it that holds the list's first entry)";

enum class Entries { MustExist, MayBeMissing };
// Throws std::runtime_error naming the file (and line) when it cannot be read, breaks the rules above,
// holds no entries or (MustExist) names a file that does not exist. `root` empty: found as above.
PathList read_path_list(const std::string& list_file, const std::string& root = "",
                        Entries entries = Entries::MustExist);
// Writes one path per line through a temporary file and a rename.
void write_path_list(const std::string& list_file, const std::vector<std::string>& paths);
// `p` if it is absolute or root is empty, else root/p.
std::string resolve_path(const std::string& root, const std::string& p);
// Output names for per-frame files: each path below the deepest folder that holds all of them, without
// its extension, with '/' as separator (VOID's <seq>/image/<ts>.png keeps its sequence, so frames that
// share a file name in different folders never write to the same output). Throws
// std::invalid_argument naming `what` when a path is listed twice.
std::vector<std::string> frame_stems(const std::vector<std::string>& paths, const std::string& what);
// Throws std::runtime_error naming both lists, their lengths and the first unmatched line.
void check_aligned(const PathList& reference, const PathList& other);

}  // namespace mondi::data
