#include "model/teachers/teacher_output.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <stdexcept>

#include "engine/image_file.h"
#include "engine/npy.h"
#include "engine/png.h"

namespace mondi::teachers {

std::string TeacherMapReport::summary() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%lld px, %.1f%% valid, %.3f..%.3f m", (long long)n_pixels,
                n_pixels ? 100.0 * double(n_valid) / double(n_pixels) : 0.0, min_depth, max_depth);
  std::string s = buf;
  if (n_nan || n_inf || n_negative)
    s += ", masked " + std::to_string(n_nan) + " NaN, " + std::to_string(n_inf) + " inf, " +
         std::to_string(n_negative) + " negative";
  return s;
}

TeacherMapReport check_teacher_map(Tensor& map, int H, int W, const std::string& what, TeacherMapPolicy policy) {
  if (!map.defined()) throw std::runtime_error(what + ": no teacher map");
  if (map.rank() == 3 && (map.dim(0) == 1 || map.dim(2) == 1) && map.numel() == int64_t(H) * W) map = map.reshape({H, W});
  if (map.rank() != 2 || map.dim(0) != H || map.dim(1) != W)
    throw std::runtime_error(what + ": teacher map is " + shape_str(map.shape()) + ", expected " + std::to_string(H) +
                             "x" + std::to_string(W) + " (the size of the sparse depth)");
  if (map.dtype() != DType::F32) map = map.to(DType::F32);
  TeacherMapReport r;
  r.n_pixels = map.numel();
  r.min_depth = std::numeric_limits<double>::infinity();
  r.max_depth = 0;
  float* d = map.data<float>();
  for (int64_t i = 0; i < map.numel(); ++i) {
    const float v = d[i];
    bool bad = false;
    if (std::isnan(v)) ++r.n_nan, bad = true;
    else if (std::isinf(v)) ++r.n_inf, bad = true;
    else if (v < 0.f) ++r.n_negative, bad = true;
    if (bad) {
      if (policy == TeacherMapPolicy::Reject)
        throw std::runtime_error(what + ": teacher map has a " +
                                 (std::isnan(v) ? std::string("NaN") : std::isinf(v) ? "infinite" : "negative") +
                                 " value at pixel (" + std::to_string(i / W) + ", " + std::to_string(i % W) + ")");
      d[i] = 0.f;
      continue;
    }
    if (v > 0.f) {
      ++r.n_valid;
      r.min_depth = std::min(r.min_depth, double(v));
      r.max_depth = std::max(r.max_depth, double(v));
    }
  }
  if (r.n_valid == 0)
    throw std::runtime_error(what + ": teacher map is all zero (no valid prediction" +
                             std::string(r.n_nan || r.n_inf || r.n_negative ? " after masking NaN/inf/negative" : "") +
                             ")");
  return r;
}

Tensor load_teacher_map(const std::string& path, int H, int W, TeacherMapPolicy policy, TeacherMapReport* report) {
  Tensor m;
  auto ends = [&](const char* s) {
    std::string e(s);
    return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
  };
  if (ends(".npy")) m = load_npy(path, DType::F32);
  else if (has_image_extension(path)) {
    if (!image_is_16bit(path))
      throw std::runtime_error(path + ": teacher maps must be 16-bit single-channel PNG or PGM files (metres x 256)");
    m = read_depth_image(path, 256.0);
  } else
    throw std::runtime_error(path + ": teacher maps must be .png or .pgm (16-bit, metres x 256) or .npy (float, metres)");
  TeacherMapReport r = check_teacher_map(m, H, W, path, policy);
  if (report) *report = r;
  return m;
}

std::vector<std::string> teacher_output_names(const std::vector<std::string>& sparse_paths) {
  namespace fs = std::filesystem;
  if (sparse_paths.empty()) return {};
  std::vector<fs::path> ps;
  for (auto& p : sparse_paths) ps.push_back(fs::path(p).lexically_normal());
  auto under = [](const fs::path& p, const fs::path& dir) {
    const std::string r = p.lexically_relative(dir).string();
    return !r.empty() && r.rfind("..", 0) != 0;
  };
  fs::path common = ps[0].parent_path();
  for (auto& p : ps)
    while (!common.empty() && !under(p.parent_path(), common)) common = common.parent_path();
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const fs::path rel = common.empty() ? ps[i].relative_path() : ps[i].lexically_relative(common);
    fs::path kept;
    for (auto& c : rel)
      if (c != "sparse_depth") kept /= c;
    kept.replace_extension(".png");
    if (!seen.insert(kept.string()).second)
      throw std::runtime_error("teacher outputs: entries " + std::to_string(i + 1) +
                               " and an earlier one map to the same output name " + kept.string());
    out.push_back(kept.string());
  }
  return out;
}

void save_teacher_map(const std::string& path, const Tensor& depth_hw) {
  // A PNG has no NaN: writing one would turn a failed teacher into silent zeros ("no prediction").
  const std::vector<double> v = depth_hw.to_vector();
  int64_t bad = 0, positive = 0;
  for (double x : v) bad += !std::isfinite(x), positive += x > 0;
  if (bad) throw std::runtime_error(path + ": teacher prediction holds " + std::to_string(bad) + " non-finite value(s)");
  if (!positive) throw std::runtime_error(path + ": teacher prediction is all zero or negative");
  write_depth_png(path, depth_hw, 256.0);
}

}  // namespace mondi::teachers
