#pragma once
// The paper's Fig. 3 for a trained run: which teacher the ensemble selected, per range of the
// distilled depth. Reads <checkpoint_path>/selection_stats.csv (written by the trainer: one row per
// depth bin, one column of pixel counts per teacher) and draws a stacked bar chart as a PNG — bar
// heights are the fraction of the bin's pixels won by each teacher, teacher i in colour
// colormap_turbo((i + 0.5) / M), bar widths proportional to the bin's share of all selected pixels
// (a thin bar for bins with few pixels). Returns the table for printing.
#include <string>
#include <vector>

namespace mondi::eval {

struct SelectionStats {
  std::vector<double> bin_lo, bin_hi;        // metres
  std::vector<std::vector<int64_t>> counts;  // [bin][teacher]
  int n_teachers() const { return counts.empty() ? 0 : int(counts[0].size()); }
};

SelectionStats read_selection_stats(const std::string& csv_path);
void write_selection_histogram(const SelectionStats& s, const std::string& png_path, int width = 640, int height = 320);
std::string format_selection_table(const SelectionStats& s, const std::vector<std::string>& teacher_names);

}  // namespace mondi::eval
