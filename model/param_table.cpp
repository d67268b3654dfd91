#include "model/param_table.h"

#include <cstdio>

namespace mondi::model {

namespace {

bool has_prefix(const std::string& label, const std::string& prefix) {
  if (label.compare(0, prefix.size(), prefix) != 0) return false;
  return label.size() == prefix.size() || label[prefix.size()] == '.';
}

std::string head(const std::string& label, int components) {
  std::size_t pos = 0;
  for (int i = 0; i < components; ++i) {
    pos = label.find('.', pos);
    if (pos == std::string::npos) return label;
    if (i + 1 < components) ++pos;
  }
  return label.substr(0, pos);
}

std::string with_commas(int64_t v) {
  std::string s = std::to_string(v), out;
  int n = 0;
  for (auto it = s.rbegin(); it != s.rend(); ++it) {
    if (n && n % 3 == 0) out.insert(out.begin(), ',');
    out.insert(out.begin(), *it);
    ++n;
  }
  return out;
}

}  // namespace

int64_t block_params(const std::vector<BlockCount>& blocks, const std::string& prefix) {
  int64_t n = 0;
  for (const auto& b : blocks)
    if (has_prefix(b.label, prefix)) n += b.params;
  return n;
}

std::string format_param_table(const std::string& title, const std::vector<BlockCount>& blocks) {
  std::string out = title + "\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-58s %12s  %s\n", "block", "params", "note");
  out += line;
  int64_t total = 0;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const auto& b = blocks[i];
    std::snprintf(line, sizeof line, "  %-58s %12s  %s\n", b.label.c_str(), with_commas(b.params).c_str(),
                  b.note.c_str());
    out += line;
    total += b.params;
    const std::string mod = head(b.label, 2), part = head(b.label, 1);
    const bool mod_ends = i + 1 == blocks.size() || head(blocks[i + 1].label, 2) != mod;
    const bool part_ends = i + 1 == blocks.size() || head(blocks[i + 1].label, 1) != part;
    int n_in_mod = 0;
    for (const auto& c : blocks) n_in_mod += head(c.label, 2) == mod;
    if (mod_ends && n_in_mod > 1 && mod != part) {
      std::snprintf(line, sizeof line, "  %-58s %12s\n", ("= " + mod).c_str(), with_commas(block_params(blocks, mod)).c_str());
      out += line;
    }
    if (part_ends) {
      std::snprintf(line, sizeof line, "  %-58s %12s\n", ("== " + part + " total").c_str(),
                    with_commas(block_params(blocks, part)).c_str());
      out += line;
    }
  }
  std::snprintf(line, sizeof line, "  %-58s %12s\n", "=== TOTAL", with_commas(total).c_str());
  out += line;
  return out;
}

}  // namespace mondi::model
