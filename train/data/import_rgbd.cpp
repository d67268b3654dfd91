#include <Eigen/Core>
#include <Eigen/Geometry>

#include "train/data/import_rgbd.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "engine/image_file.h"
#include "engine/png.h"
#include "train/data/corner_points.h"
#include "train/data/path_list.h"

namespace mondi::data {
namespace fs = std::filesystem;
namespace {

std::runtime_error import_error(const std::string& what) { return std::runtime_error("import-rgbd: " + what); }

struct Stamped {
  double t;
  std::vector<std::string> fields;
  int line;
};

std::vector<Stamped> read_stamped(const fs::path& file, std::size_t min_fields) {
  std::ifstream f(file);
  if (!f) throw import_error(file.string() + ": cannot open file");
  std::vector<Stamped> out;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    auto b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    std::istringstream ss(line);
    Stamped s;
    s.line = n;
    std::string tok;
    while (ss >> tok) s.fields.push_back(tok);
    if (s.fields.size() < min_fields)
      throw import_error(file.string() + ":" + std::to_string(n) + ": expected " + std::to_string(min_fields) +
                         " fields, found " + std::to_string(s.fields.size()));
    try {
      s.t = std::stod(s.fields[0]);
    } catch (const std::exception&) {
      throw import_error(file.string() + ":" + std::to_string(n) + ": bad timestamp '" + s.fields[0] + "'");
    }
    if (!std::isfinite(s.t)) throw import_error(file.string() + ":" + std::to_string(n) + ": bad timestamp '" + s.fields[0] + "'");
    // Pairing by nearest timestamp is only meaningful for a strictly increasing time line: a repeated
    // or backwards stamp would silently pair images with the wrong depth.
    if (!out.empty() && !(s.t > out.back().t))
      throw import_error(file.string() + ":" + std::to_string(n) + ": timestamp " + s.fields[0] +
                         (s.t == out.back().t ? " repeats" : " goes backwards from") + " line " +
                         std::to_string(out.back().line) + " (" + out.back().fields[0] +
                         "); timestamps must increase strictly");
    out.push_back(std::move(s));
  }
  return out;
}

// Index of the entry nearest to t within max_dt, or -1.
int64_t nearest(const std::vector<Stamped>& v, double t, double max_dt) {
  auto it = std::lower_bound(v.begin(), v.end(), t, [](const Stamped& s, double x) { return s.t < x; });
  int64_t best = -1;
  double best_dt = max_dt;
  for (auto c : {it, it == v.begin() ? it : it - 1}) {
    if (c == v.end()) continue;
    double dt = std::abs(c->t - t);
    if (dt <= best_dt) best_dt = dt, best = int64_t(c - v.begin());
  }
  return best;
}

Mat4 pose_from_tum(const std::vector<std::string>& f, const std::string& where) {
  double v[7];
  try {
    for (int i = 0; i < 7; ++i) v[i] = std::stod(f[std::size_t(1 + i)]);
  } catch (const std::exception&) {
    throw import_error(where + ": malformed pose");
  }
  // TUM order: tx ty tz qx qy qz qw (Eigen's constructor takes w first).
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (!(q.norm() > 0) || !std::isfinite(q.norm())) throw import_error(where + ": zero or non-finite quaternion");
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  Mat4 T = mat4_identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T[std::size_t(4 * i + j)] = R(i, j);
    T[std::size_t(4 * i + 3)] = v[i];
  }
  return T;
}

Mat4 read_mat4(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw import_error(path + ": cannot open file");
  Mat4 T{};
  for (int i = 0; i < 16; ++i)
    if (!(f >> T[std::size_t(i)])) throw import_error(path + ": expected 16 numbers (4x4 camera-to-world pose)");
  return T;
}

RgbdSequence scan_tum(const fs::path& dir, const ImportOptions& o) {
  RgbdSequence s;
  s.format = "tum";
  auto rgb = read_stamped(dir / "rgb.txt", 2), depth = read_stamped(dir / "depth.txt", 2);
  std::vector<Stamped> gt;
  if (fs::exists(dir / "groundtruth.txt")) gt = read_stamped(dir / "groundtruth.txt", 8);
  for (const auto& r : rgb) {
    int64_t d = nearest(depth, r.t, o.max_time_diff);
    if (d < 0) continue;
    RgbdFrame f;
    f.id = int64_t(s.frames.size());
    f.name = r.fields[0];
    f.color = (dir / r.fields[1]).string();
    f.depth = (dir / depth[std::size_t(d)].fields[1]).string();
    int64_t p = gt.empty() ? -1 : nearest(gt, r.t, o.max_time_diff);
    if (p >= 0) {
      f.has_pose = true;
      f.camera_to_world = pose_from_tum(gt[std::size_t(p)].fields,
                                        (dir / "groundtruth.txt").string() + ":" + std::to_string(gt[std::size_t(p)].line));
    }
    s.frames.push_back(f);
  }
  s.depth_scale = 5000;
  return s;
}

RgbdSequence scan_numbered(const fs::path& dir, bool sun3d) {
  RgbdSequence s;
  s.format = sun3d ? "sun3d" : "plain";
  const std::regex pat = sun3d ? std::regex(R"(frame-(\d+)\.color\.png)") : std::regex(R"((\d+)\.(png|ppm))");
  for (const auto& e : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string fn = e.path().filename().string();
    if (!std::regex_match(fn, m, pat)) continue;
    RgbdFrame f;
    f.id = std::stoll(m[1].str());
    f.name = sun3d ? "frame-" + m[1].str() : m[1].str();
    f.color = e.path().string();
    f.depth = (dir / (sun3d ? f.name + ".depth.png" : f.name + "_depth.png")).string();
    if (!sun3d && !fs::exists(f.depth) && fs::exists(dir / (f.name + "_depth.pgm")))
      f.depth = (dir / (f.name + "_depth.pgm")).string();
    if (!fs::exists(f.depth)) throw import_error(f.color + ": no matching depth image " + f.depth);
    const std::string pose = (dir / (f.name + ".pose.txt")).string();
    if (sun3d && fs::exists(pose)) {
      f.has_pose = true;
      f.camera_to_world = read_mat4(pose);
    }
    s.frames.push_back(f);
  }
  std::sort(s.frames.begin(), s.frames.end(), [](const RgbdFrame& a, const RgbdFrame& b) { return a.id < b.id; });
  for (std::size_t i = 1; i < s.frames.size(); ++i)
    if (s.frames[i].id == s.frames[i - 1].id)
      throw import_error(dir.string() + ": two frames with number " + std::to_string(s.frames[i].id) + " (" +
                         s.frames[i - 1].color + ", " + s.frames[i].color + ")");
  s.depth_scale = sun3d ? 1000 : 0;  // the plain layout does not record its unit
  return s;
}

std::string rel(const fs::path& p, const fs::path& root) { return fs::relative(p, root).generic_string(); }

Tensor read_raw_depth(const std::string& path, double scale) {
  Tensor d = read_depth_image(path, scale);
  float* v = d.data<float>();
  for (int64_t i = 0; i < d.numel(); ++i) v[i] = float(std::floor(double(v[i]) * 256.0) / 256.0);  // storage grid
  return d;
}

// Median of the positive values of a depth map (0 when it has none).
double median_valid(const Tensor& d) {
  std::vector<float> v;
  const float* p = d.data<float>();
  for (int64_t i = 0; i < d.numel(); ++i)
    if (p[i] > 0) v.push_back(p[i]);
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

RgbdSequence scan_rgbd_folder(const ImportOptions& o) {
  const fs::path dir(o.input);
  if (o.input.empty()) throw import_error("no input folder given");
  if (!fs::is_directory(dir)) throw import_error(o.input + ": not a folder");
  std::string fmt = o.format;
  if (fmt == "auto") {
    bool has_sun3d = false, has_plain = false;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string fn = e.path().filename().string();
      has_sun3d |= std::regex_match(fn, std::regex(R"(frame-\d+\.color\.png)"));
      has_plain |= std::regex_match(fn, std::regex(R"(\d+_depth\.(png|pgm))"));
    }
    fmt = fs::exists(dir / "rgb.txt") && fs::exists(dir / "depth.txt") ? "tum"
          : has_sun3d                                                   ? "sun3d"
          : has_plain                                                   ? "plain"
                                                                        : "";
    if (fmt.empty())
      throw import_error(o.input + ": no known layout (rgb.txt + depth.txt, frame-N.color.png, or N.png + N_depth.png)");
  }
  RgbdSequence s;
  if (fmt == "tum") s = scan_tum(dir, o);
  else if (fmt == "sun3d") s = scan_numbered(dir, true);
  else if (fmt == "plain") s = scan_numbered(dir, false);
  else throw import_error("--format must be auto, tum, sun3d or plain (got '" + o.format + "')");
  if (s.frames.empty()) throw import_error(o.input + ": no frames found (" + fmt + " layout)");
  if (o.depth_scale > 0) s.depth_scale = o.depth_scale;
  if (o.K) s.K = *o.K;
  else if (fs::exists(dir / "camera-intrinsics.txt")) s.K = read_intrinsics((dir / "camera-intrinsics.txt").string());
  else throw import_error(o.input + ": no camera-intrinsics.txt; give the intrinsics (--fx --fy --cx --cy or --intrinsics)");
  check_pinhole(s.K, o.input + " intrinsics");
  if (!(s.depth_scale > 0))
    throw import_error(o.input + ": the plain layout does not record its depth unit; give --depth_scale (raw value per "
                       "metre: 1000 for millimetres, 5000 for TUM's fifth-millimetres)");
  return s;
}

ImportResult import_rgbd(const ImportOptions& o) {
  if (o.output.empty()) throw import_error("no output folder given");
  if (o.delta < 1) throw import_error("--delta must be >= 1");
  if (o.n_points < 0) throw import_error("--n_points must be >= 0");
  if (o.n_points == 0 && !(o.density > 0 && o.density <= 1))
    throw import_error("--density must be in (0, 1] (got " + std::to_string(o.density) + ")");
  if (!(o.corners.max_depth >= 0) || !std::isfinite(o.corners.max_depth))
    throw import_error("--max_point_depth must be >= 0 (got " + std::to_string(o.corners.max_depth) + ")");
  for (int k : o.nested_points)
    if (k < 1 || (o.n_points > 0 && k >= o.n_points))
      throw import_error("--nested_points: " + std::to_string(k) + " must be at least 1 and below --n_points (" +
                         std::to_string(o.n_points) + ")");
  if (std::set<int>(o.nested_points.begin(), o.nested_points.end()).size() != o.nested_points.size())
    throw import_error("--nested_points: a count is given twice");
  if (!(o.depth_scale >= 0) || !std::isfinite(o.depth_scale))
    throw import_error("--depth_scale must be > 0, or 0 for the layout's default (got " + std::to_string(o.depth_scale) + ")");
  if (o.singles != "unpaired" && o.singles != "all" && o.singles != "none")
    throw import_error("--singles must be unpaired, all or none (got '" + o.singles + "')");
  ImportResult res;
  res.sequence = scan_rgbd_folder(o);
  const RgbdSequence& seq = res.sequence;
  std::string name = o.sequence;
  if (name.empty()) {
    fs::path p = fs::path(o.input).lexically_normal();
    if (p.filename().empty()) p = p.parent_path();
    name = p.filename().string();
  }
  const fs::path root(o.output), base = root / "data" / name;
  for (const char* sub : {"image", "image_single", "sparse_depth", "validity_map", "ground_truth", "pose"})
    fs::create_directories(base / sub);
  auto sparse_dir = [&](int k) { return base / ("sparse_depth_" + std::to_string(k)); };
  auto validity_dir = [&](int k) { return base / ("validity_map_" + std::to_string(k)); };
  for (int k : o.nested_points) fs::create_directories(sparse_dir(k)), fs::create_directories(validity_dir(k));
  write_intrinsics_npy((base / "K.npy").string(), seq.K);
  write_intrinsics_txt((base / "K.txt").string(), seq.K);

  std::map<int64_t, std::size_t> by_id;
  for (std::size_t i = 0; i < seq.frames.size(); ++i) by_id[seq.frames[i].id] = i;

  std::vector<std::string> tr_img, tr_sz, tr_val, tr_gt, tr_K, tr_pose, te_img, te_sz, te_val, te_gt, te_K;
  std::map<int, std::vector<std::string>> tr_nested_sz, tr_nested_val, te_nested_sz, te_nested_val;
  bool all_triplets_posed = true;
  int64_t H = -1, W = -1;
  std::vector<double> frame_medians;
  for (const RgbdFrame& f : seq.frames) {
    Tensor image = read_image(f.color);
    Tensor gt = read_raw_depth(f.depth, seq.depth_scale);
    if (gt.dim(0) != image.dim(0) || gt.dim(1) != image.dim(1))
      throw import_error(f.depth + " is " + std::to_string(gt.dim(0)) + "x" + std::to_string(gt.dim(1)) + " but " +
                         f.color + " is " + std::to_string(image.dim(0)) + "x" + std::to_string(image.dim(1)));
    if (H < 0) H = image.dim(0), W = image.dim(1);
    if (image.dim(0) != H || image.dim(1) != W)
      throw import_error(f.color + ": frame size differs from the first frame of the sequence");
    const int n = o.n_points > 0 ? o.n_points : int(std::lround(o.density * double(H * W)));
    frame_medians.push_back(median_valid(gt));
    for (int k : o.nested_points)
      if (k >= n)
        throw import_error("--nested_points: " + std::to_string(k) + " is not below the " + std::to_string(n) +
                           " points per frame of " + f.color);
    const std::vector<int64_t> order = corner_point_order(image, gt, o.corners, n);
    // The depth at the first k pixels of the ranking.
    auto sparse_of = [&](std::size_t k) {
      Tensor sp = Tensor::zeros({H, W});
      for (std::size_t j = 0; j < std::min(k, order.size()); ++j)
        sp.data<float>()[order[j]] = gt.data<float>()[order[j]];
      return sp;
    };
    const int64_t points = int64_t(order.size());
    if (points == 0) ++res.n_frames_without_points;
    res.n_points_total += points;
    const std::string fn = f.name + ".png";
    const Tensor sparse = sparse_of(order.size());
    write_depth((base / "sparse_depth" / fn).string(), sparse);
    write_validity((base / "validity_map" / fn).string(), validity_from_depth(sparse));
    write_depth((base / "ground_truth" / fn).string(), gt);
    for (int k : o.nested_points) {
      const Tensor sk = sparse_of(std::size_t(k));
      write_depth((sparse_dir(k) / fn).string(), sk);
      write_validity((validity_dir(k) / fn).string(), validity_from_depth(sk));
    }
    auto add_nested = [&](std::map<int, std::vector<std::string>>& sz, std::map<int, std::vector<std::string>>& val) {
      for (int k : o.nested_points) {
        sz[k].push_back(rel(sparse_dir(k) / fn, root));
        val[k].push_back(rel(validity_dir(k) / fn, root));
      }
    };

    auto prev = by_id.find(f.id - o.delta), next = by_id.find(f.id + o.delta);
    const bool triplet = prev != by_id.end() && next != by_id.end();
    if (triplet) {
      const RgbdFrame &fp = seq.frames[prev->second], &fn_ = seq.frames[next->second];
      Tensor ip = read_image(fp.color), in = read_image(fn_.color);
      write_image_triplet((base / "image" / fn).string(), ip, image, in);
      tr_img.push_back(rel(base / "image" / fn, root));
      tr_sz.push_back(rel(base / "sparse_depth" / fn, root));
      tr_val.push_back(rel(base / "validity_map" / fn, root));
      tr_gt.push_back(rel(base / "ground_truth" / fn, root));
      tr_K.push_back(rel(base / "K.npy", root));
      add_nested(tr_nested_sz, tr_nested_val);
      if (f.has_pose && fp.has_pose && fn_.has_pose) {
        RelativePoses p;
        p.to_prev = mat4_mul(mat4_rigid_inverse(fp.camera_to_world), f.camera_to_world);
        p.to_next = mat4_mul(mat4_rigid_inverse(fn_.camera_to_world), f.camera_to_world);
        write_pose_file((base / "pose" / (f.name + ".txt")).string(), p);
        tr_pose.push_back(rel(base / "pose" / (f.name + ".txt"), root));
        ++res.n_triplets_posed;
      } else {
        all_triplets_posed = false;
      }
      ++res.n_triplets;
    }
    if (o.singles == "all" || (o.singles == "unpaired" && !triplet)) {
      write_image((base / "image_single" / fn).string(), image);
      te_img.push_back(rel(base / "image_single" / fn, root));
      te_sz.push_back(rel(base / "sparse_depth" / fn, root));
      te_val.push_back(rel(base / "validity_map" / fn, root));
      te_gt.push_back(rel(base / "ground_truth" / fn, root));
      te_K.push_back(rel(base / "K.npy", root));
      add_nested(te_nested_sz, te_nested_val);
      ++res.n_singles;
    }
  }
  // RGB-D cameras see roughly 0.3–10 m; a median far outside says the depth unit is wrong.
  std::vector<double> med;
  for (double m : frame_medians)
    if (m > 0) med.push_back(m);
  if (!med.empty()) {
    std::nth_element(med.begin(), med.begin() + std::ptrdiff_t(med.size() / 2), med.end());
    res.median_depth = med[med.size() / 2];
    if (res.median_depth < 0.3 || res.median_depth > 10)
      res.warnings.push_back("median depth " + std::to_string(res.median_depth) + " m at depth scale " +
                             std::to_string(seq.depth_scale) +
                             " per metre is implausible for an RGB-D camera; check --depth_scale");
  } else {
    res.warnings.push_back("no frame has any valid depth");
  }
  if (res.n_frames_without_points > 0)
    res.warnings.push_back(std::to_string(res.n_frames_without_points) + " frame(s) got no sparse point");
  auto list = [&](const std::string& file, const std::vector<std::string>& v) {
    if (v.empty()) return;
    write_path_list((root / file).string(), v);
    res.lists.push_back((root / file).string());
  };
  list("train_image.txt", tr_img), list("train_sparse_depth.txt", tr_sz), list("train_validity_map.txt", tr_val);
  list("train_ground_truth.txt", tr_gt), list("train_intrinsics.txt", tr_K);
  res.wrote_poses = !tr_img.empty() && all_triplets_posed;
  if (res.wrote_poses) list("train_pose.txt", tr_pose);
  list("test_image.txt", te_img), list("test_sparse_depth.txt", te_sz), list("test_validity_map.txt", te_val);
  list("test_ground_truth.txt", te_gt), list("test_intrinsics.txt", te_K);
  for (int k : o.nested_points) {
    const std::string ks = "_" + std::to_string(k) + ".txt";
    list("train_sparse_depth" + ks, tr_nested_sz[k]), list("train_validity_map" + ks, tr_nested_val[k]);
    list("test_sparse_depth" + ks, te_nested_sz[k]), list("test_validity_map" + ks, te_nested_val[k]);
  }
  return res;
}

}  // namespace mondi::data
