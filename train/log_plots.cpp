#include "train/log_plots.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "engine/canvas.h"

namespace mondi::train {

int CsvLog::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return int(i);
  return -1;
}

std::vector<double> CsvLog::values(int c) const {
  std::vector<double> v;
  for (const auto& r : rows) v.push_back(r.at(std::size_t(c)));
  return v;
}

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string f;
  std::istringstream ss(line);
  while (std::getline(ss, f, ',')) out.push_back(f);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

std::string trimmed(std::string s) {
  const auto b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

// A field as a double: any strtod number, "nan" or "inf" included; the whole field must be used.
bool parse_number(const std::string& f, double& v) {
  if (f.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(f.c_str(), &end);
  return end == f.c_str() + f.size() && errno != ERANGE;
}

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + (line > 0 ? ": line " + std::to_string(line) : std::string()) + ": " + what);
}

int need(const CsvLog& log, const std::string& name) {
  const int c = log.column(name);
  if (c < 0) {
    std::string have;
    for (const auto& n : log.columns) have += (have.empty() ? "" : ",") + n;
    fail(log.path, 0, "no '" + name + "' column (columns: " + have + ")");
  }
  return c;
}

Series series_of(const CsvLog& log, int x, int y, std::string name) {
  return {std::move(name), log.values(x), log.values(y)};
}

}  // namespace

CsvLog read_csv_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, 0, "cannot open the file");
  CsvLog log;
  log.path = path;
  std::string line;
  int n = 0, blank_at = 0;
  if (!std::getline(in, line)) fail(path, 0, "the file is empty (expected a header line)");
  ++n;
  line = trimmed(line);
  if (line.empty()) fail(path, 1, "the header line is blank");
  std::set<std::string> seen;
  for (std::string c : split(line)) {
    c = trimmed(c);
    if (c.empty()) fail(path, 1, "the header has an empty column name");
    if (!seen.insert(c).second) fail(path, 1, "the header names column '" + c + "' twice");
    log.columns.push_back(c);
  }
  const int skipped = log.column("skipped");
  while (std::getline(in, line)) {
    ++n;
    line = trimmed(line);
    if (line.empty()) {
      if (!blank_at) blank_at = n;
      continue;
    }
    if (blank_at) fail(path, blank_at, "blank line between rows");
    const std::vector<std::string> f = split(line);
    std::vector<double> row(log.columns.size(), NAN);
    if (f.size() > log.columns.size())
      fail(path, n, std::to_string(f.size()) + " fields, the header has " + std::to_string(log.columns.size()));
    for (std::size_t i = 0; i < f.size(); ++i)
      if (!parse_number(trimmed(f[i]), row[i]))
        fail(path, n, "column '" + log.columns[i] + "': '" + trimmed(f[i]) + "' is not a number");
    if (f.size() < log.columns.size()) {
      // Only a skipped step may lack its trailing win_teacher fields.
      bool ok = skipped >= 0 && std::size_t(skipped) < f.size() && row[std::size_t(skipped)] == 1;
      for (std::size_t i = f.size(); ok && i < log.columns.size(); ++i) ok = log.columns[i].rfind("win_teacher", 0) == 0;
      if (!ok)
        fail(path, n, std::to_string(f.size()) + " fields, the header has " + std::to_string(log.columns.size()));
    }
    log.rows.push_back(std::move(row));
  }
  if (log.rows.empty()) fail(path, 0, "no rows under the header");
  return log;
}

Image8 plot_losses(const CsvLog& log, PlotSize size, bool log_y) {
  const int step = need(log, "step");
  need(log, "loss");
  static const std::pair<const char*, const char*> kTerms[] = {
      {"loss", "loss (total)"},       {"loss_md", "md (distillation)"}, {"loss_co", "co (colour)"},
      {"loss_st", "st (structure)"},  {"loss_sm", "sm (smoothness)"},  {"loss_sz", "sz (sparse depth)"}};
  std::vector<Series> s;
  for (const auto& [col, name] : kTerms) {
    const int c = log.column(col);
    if (c < 0) continue;
    const std::vector<double> v = log.values(c);
    const bool all_zero = std::all_of(v.begin(), v.end(), [](double x) { return x == 0 || std::isnan(x); });
    if (all_zero && std::string(col) != "loss") continue;
    s.push_back(series_of(log, step, c, name));
    if (std::string(col) == "loss") s.back().thickness = 6;  // wide and first: terms that equal it stay visible
  }
  ChartSpec spec;
  spec.title = "loss terms over training steps" + std::string(log_y ? " (log scale; terms that are all 0 left out)" : "");
  spec.x_label = "step";
  spec.integer_x = true;
  spec.y_label = "loss";
  spec.width = size.width, spec.height = size.height;
  spec.log_y = log_y;
  return draw_line_chart(spec, s);
}

Image8 plot_validation(const CsvLog& log, PlotSize size) {
  const int step = need(log, "step");
  const int mae = log.column("mae_mm"), rmse = log.column("rmse_mm"), imae = log.column("imae_per_km"),
            irmse = log.column("irmse_per_km");
  if (mae < 0 && rmse < 0 && imae < 0 && irmse < 0)
    fail(log.path, 0, "none of the columns mae_mm, rmse_mm, imae_per_km, irmse_per_km");
  std::vector<Series> mm, per_km;
  if (mae >= 0) mm.push_back(series_of(log, step, mae, "MAE"));
  if (rmse >= 0) mm.push_back(series_of(log, step, rmse, "RMSE"));
  if (imae >= 0) per_km.push_back(series_of(log, step, imae, "iMAE"));
  if (irmse >= 0) per_km.push_back(series_of(log, step, irmse, "iRMSE"));
  ChartSpec spec;
  spec.width = size.width / 2, spec.height = size.height;
  spec.x_label = "step";
  spec.integer_x = true;
  spec.title = "validation: MAE, RMSE";
  spec.y_label = "mm";
  const Image8 left = draw_line_chart(spec, mm);
  spec.title = "validation: iMAE, iRMSE";
  spec.y_label = "1/km";
  const Image8 right = draw_line_chart(spec, per_km);
  Canvas c(left.W + right.W, std::max(left.H, right.H));
  c.blit(left, 0, 0);
  c.blit(right, left.W, 0);
  return c.take();
}

bool has_teacher_shares(const CsvLog& log) { return log.column("win_teacher0") >= 0; }

Image8 plot_teacher_shares(const CsvLog& log, const std::vector<std::string>& names, PlotSize size) {
  const int step = need(log, "step");
  need(log, "win_teacher0");
  std::vector<Series> s;
  for (int i = 0;; ++i) {
    const int c = log.column("win_teacher" + std::to_string(i));
    if (c < 0) break;
    s.push_back(series_of(log, step, c, std::size_t(i) < names.size() ? names[std::size_t(i)] : "teacher " + std::to_string(i)));
  }
  ChartSpec spec;
  spec.title = "share of the selected pixels won by each teacher";
  spec.x_label = "step";
  spec.integer_x = true;
  spec.y_label = "share";
  spec.width = size.width, spec.height = size.height;
  spec.y_min = 0, spec.y_max = 1;
  return draw_line_chart(spec, s);
}

}  // namespace mondi::train
