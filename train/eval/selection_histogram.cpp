#include "train/eval/selection_histogram.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "engine/colormap.h"
#include "engine/file_reader.h"
#include "engine/png.h"

namespace mondi::eval {

SelectionStats read_selection_stats(const std::string& path) {
  const std::string text = read_file_bytes(path, uint64_t(1) << 24, "selection stats");
  auto fail = [&](int line, const std::string& what) -> std::runtime_error {
    return std::runtime_error("selection stats " + path + ":" + std::to_string(line) + ": " + what);
  };
  std::stringstream f(text);
  std::string line;
  if (!std::getline(f, line) || line.rfind("depth_min_m,depth_max_m", 0) != 0)
    throw std::runtime_error("selection stats " + path + ": not a selection_stats.csv written by mondi train");
  SelectionStats s;
  int lineno = 1;
  while (std::getline(f, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() < 3 || cells.size() > 2 + 1024) throw fail(lineno, "malformed row");
    auto number = [&](const std::string& c) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      if (c.empty() || *end || !std::isfinite(v)) throw fail(lineno, "not a number: '" + c + "'");
      return v;
    };
    s.bin_lo.push_back(number(cells[0]));
    s.bin_hi.push_back(number(cells[1]));
    std::vector<int64_t> c;
    for (size_t i = 2; i < cells.size(); ++i) {
      const double v = number(cells[i]);
      // Counts are pixel counts: whole, non-negative, and small enough that their sums stay exact.
      if (v < 0 || v != std::floor(v) || v > 9007199254740992.0) throw fail(lineno, "bad pixel count '" + cells[i] + "'");
      c.push_back(int64_t(v));
    }
    if (!s.counts.empty() && c.size() != s.counts[0].size()) throw fail(lineno, "has a different teacher count");
    if (s.counts.size() == 4096) throw fail(lineno, "too many rows");
    s.counts.push_back(c);
  }
  return s;
}

void write_selection_histogram(const SelectionStats& s, const std::string& png_path, int width, int height) {
  const int M = s.n_teachers();
  const size_t B = s.counts.size();
  Image8 img{height, width, 3, std::vector<uint8_t>(size_t(width) * height * 3, 255)};
  std::vector<int64_t> totals(B, 0);
  int64_t all = 0;
  for (size_t b = 0; b < B; ++b) {
    for (int i = 0; i < M; ++i) totals[b] += s.counts[b][i];
    all += totals[b];
  }
  if (all == 0 || M == 0) {
    write_png8(png_path, img);
    return;
  }
  // Equal-width slots per bin; the bar fills a fraction of its slot that grows with the bin's pixel share.
  const double slot = double(width) / double(B);
  const int64_t max_total = *std::max_element(totals.begin(), totals.end());
  for (size_t b = 0; b < B; ++b) {
    if (totals[b] == 0) continue;
    const double share = std::max(0.15, double(totals[b]) / double(max_total));
    const int x0 = int(b * slot + 0.5 * slot * (1 - share * 0.9)), x1 = int(b * slot + 0.5 * slot * (1 + share * 0.9));
    double acc = 0;
    for (int i = 0; i < M; ++i) {
      const double frac = double(s.counts[b][i]) / double(totals[b]);
      const int y1 = height - int(acc * height), y0 = height - int((acc + frac) * height);
      acc += frac;
      const Rgb8 c = colormap_turbo((i + 0.5) / M);
      for (int y = std::max(0, y0); y < std::min(height, y1); ++y)
        for (int x = std::max(0, x0); x < std::min(width, x1); ++x) {
          uint8_t* p = &img.px[(size_t(y) * width + x) * 3];
          p[0] = c.r;
          p[1] = c.g;
          p[2] = c.b;
        }
    }
  }
  write_png8(png_path, img);
}

std::string format_selection_table(const SelectionStats& s, const std::vector<std::string>& names) {
  std::ostringstream os;
  const int M = s.n_teachers();
  os << "depth range (m)";
  for (int i = 0; i < M; ++i) os << " | " << (i < int(names.size()) ? names[i] : "teacher" + std::to_string(i));
  os << " | pixels\n";
  for (size_t b = 0; b < s.counts.size(); ++b) {
    int64_t t = 0;
    for (auto c : s.counts[b]) t += c;
    if (t == 0) continue;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2f-%.2f", s.bin_lo[b], s.bin_hi[b]);
    os << buf;
    for (int i = 0; i < M; ++i) {
      std::snprintf(buf, sizeof buf, " | %5.1f%%", 100.0 * double(s.counts[b][i]) / double(t));
      os << buf;
    }
    os << " | " << t << "\n";
  }
  return os.str();
}

}  // namespace mondi::eval
