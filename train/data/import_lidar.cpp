#include "train/data/import_lidar.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <regex>
#include <stdexcept>

#include "engine/crc32.h"
#include "engine/file_reader.h"
#include "engine/file_writer.h"
#include "engine/png.h"
#include "engine/rng.h"
#include "train/data/kitti_oxts.h"
#include "train/data/path_list.h"

namespace mondi::data {
namespace fs = std::filesystem;
namespace {

constexpr uint64_t kMaxScanBytes = 64ull << 20;
constexpr uint64_t kMaxImageBytes = 256ull << 20;

std::runtime_error import_error(const std::string& what) { return std::runtime_error("import-lidar: " + what); }
OptionError option_error(const std::string& what) { return OptionError("import-lidar: " + what); }

struct LidarFrame {
  int64_t id = 0;
  std::string stem, scan, image, calib, oxts;
};

struct LidarSequence {
  std::string name;
  fs::path date_dir;  // raw
  std::vector<LidarFrame> frames;  // sorted by id
};

// Files "<digits><ext>" of `dir`, sorted by number; two names with one number are an error.
std::vector<std::pair<int64_t, std::string>> numbered_files(const fs::path& dir, const std::string& ext) {
  if (!fs::is_directory(dir)) throw import_error(dir.string() + ": folder not found");
  const std::regex pat("(\\d{1,18})\\" + ext);
  std::vector<std::pair<int64_t, std::string>> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string fn = e.path().filename().string();
    if (!std::regex_match(fn, m, pat)) continue;
    out.emplace_back(std::stoll(m[1].str()), m[1].str());
  }
  std::sort(out.begin(), out.end());
  for (std::size_t i = 1; i < out.size(); ++i)
    if (out[i].first == out[i - 1].first)
      throw import_error(dir.string() + ": two scans with number " + std::to_string(out[i].first) + " (" +
                         out[i - 1].second + ext + ", " + out[i].second + ext + ")");
  if (out.empty()) throw import_error(dir.string() + ": no NNNNNN" + ext + " files");
  return out;
}

LidarSequence scan_raw_drive(const fs::path& drive, int camera) {
  LidarSequence s;
  fs::path d = drive.lexically_normal();
  if (d.filename().empty()) d = d.parent_path();
  s.name = d.filename().string();
  s.date_dir = d.parent_path();
  const std::string cam = "image_0" + std::to_string(camera);
  for (const auto& [id, stem] : numbered_files(d / "velodyne_points" / "data", ".bin")) {
    LidarFrame f;
    f.id = id;
    f.stem = stem;
    f.scan = (d / "velodyne_points" / "data" / (stem + ".bin")).string();
    f.image = (d / cam / "data" / (stem + ".png")).string();
    f.oxts = (d / "oxts" / "data" / (stem + ".txt")).string();
    s.frames.push_back(f);
  }
  return s;
}

std::vector<LidarSequence> scan_raw(const LidarImportOptions& o) {
  const fs::path in(o.input);
  std::vector<LidarSequence> seqs;
  if (fs::is_directory(in / "velodyne_points")) {
    if (!o.drive.empty()) throw option_error("--drive applies only when --input is a date folder");
    seqs.push_back(scan_raw_drive(in, o.camera));
  } else {
    std::vector<fs::path> drives;
    for (const auto& e : fs::directory_iterator(in)) {
      const std::string fn = e.path().filename().string();
      if (e.is_directory() && fn.size() > 5 && fn.ends_with("_sync") && (o.drive.empty() || fn == o.drive))
        drives.push_back(e.path());
    }
    std::sort(drives.begin(), drives.end());
    if (drives.empty())
      throw import_error(o.input + (o.drive.empty() ? ": no <drive>_sync folder"
                                                    : ": no drive folder '" + o.drive + "' (--drive)"));
    for (const auto& d : drives) seqs.push_back(scan_raw_drive(d, o.camera));
  }
  for (const auto& s : seqs)
    for (const char* f : {"calib_cam_to_cam.txt", "calib_velo_to_cam.txt"})
      if (!fs::exists(s.date_dir / f))
        throw import_error(s.date_dir.string() + ": no " + f + " (the raw-data layout keeps it in the date folder)");
  return seqs;
}

LidarSequence scan_object(const LidarImportOptions& o) {
  LidarSequence s;
  fs::path in = fs::path(o.input).lexically_normal();
  if (in.filename().empty()) in = in.parent_path();
  s.name = o.sequence.empty() ? in.filename().string() : o.sequence;
  if (s.name.empty() || s.name == "." || s.name == "..")
    throw import_error(o.input + ": cannot name the output sequence after this folder; give --sequence");
  const std::string cam = "image_" + std::to_string(o.camera);
  for (const auto& [id, stem] : numbered_files(in / "velodyne", ".bin")) {
    LidarFrame f;
    f.id = id;
    f.stem = stem;
    f.scan = (in / "velodyne" / (stem + ".bin")).string();
    f.image = (in / cam / (stem + ".png")).string();
    f.calib = (in / "calib" / (stem + ".txt")).string();
    s.frames.push_back(f);
  }
  return s;
}

void check_options(const LidarImportOptions& o) {
  if (o.input.empty()) throw option_error("no input folder given (--input)");
  if (o.output.empty()) throw option_error("no output folder given (--output)");
  if (o.layout != "auto" && o.layout != "raw" && o.layout != "object")
    throw option_error("--layout must be auto, raw or object (got '" + o.layout + "')");
  if (o.camera != 2 && o.camera != 3) throw option_error("--camera must be 2 or 3 (got " + std::to_string(o.camera) + ")");
  if (!(o.min_depth > 0) || !std::isfinite(o.min_depth))
    throw option_error("--min_depth must be > 0 (got " + std::to_string(o.min_depth) + ")");
  // 16-bit PNG at 1/256 m per step: 65535 / 256 ≈ 255.996 m is the largest storable depth.
  if (!(o.max_depth > o.min_depth) || !(o.max_depth <= 255))
    throw option_error("--max_depth must be in (--min_depth, 255] (got " + std::to_string(o.max_depth) + ")");
  if (o.ground_truth != "none" && o.ground_truth != "accumulate" && o.ground_truth != "holdout")
    throw option_error("--ground_truth must be none, accumulate or holdout (got '" + o.ground_truth + "')");
  if (o.accumulate < 1 || o.accumulate > 100)
    throw option_error("--accumulate must be in [1, 100] (got " + std::to_string(o.accumulate) + ")");
  if (o.occlusion_radius < 0 || o.occlusion_radius > 50)
    throw option_error("--occlusion_radius must be in [0, 50] (got " + std::to_string(o.occlusion_radius) + ")");
  if (!(o.occlusion_margin >= 0 && o.occlusion_margin <= 0.99))
    throw option_error("--occlusion_margin must be in [0, 0.99] (got " + std::to_string(o.occlusion_margin) + ")");
  if (!(o.holdout_fraction > 0 && o.holdout_fraction <= 0.99))
    throw option_error("--holdout_fraction must be in (0, 0.99] (got " + std::to_string(o.holdout_fraction) + ")");
  if (o.list_prefix.empty() || o.list_prefix.find('/') != std::string::npos)
    throw option_error("--list_prefix must be a non-empty file-name prefix without '/' (got '" + o.list_prefix + "')");
  if (o.sequence.find('/') != std::string::npos)
    throw option_error("--sequence must be a folder name without '/' (got '" + o.sequence + "')");
}

std::string size_str(int64_t H, int64_t W) { return std::to_string(W) + "x" + std::to_string(H); }

}  // namespace

std::vector<LidarPoint> read_velodyne_bin(const std::string& path) {
  const std::string bytes = read_file_bytes(path, kMaxScanBytes, "velodyne");
  if (bytes.size() % 16 != 0)
    throw FormatError(path, "size " + std::to_string(bytes.size()) +
                                " bytes is not a multiple of 16 (a point is 4 float32: x, y, z, reflectance)");
  std::vector<LidarPoint> pts(bytes.size() / 16);
  static_assert(sizeof(LidarPoint) == 16 && std::endian::native == std::endian::little);
  if (!pts.empty()) std::memcpy(pts.data(), bytes.data(), bytes.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (!std::isfinite(pts[i].x) || !std::isfinite(pts[i].y) || !std::isfinite(pts[i].z))
      throw FormatError(path, "point " + std::to_string(i) + " (byte " + std::to_string(16 * i) +
                                  ") has a non-finite coordinate");
  return pts;
}

int64_t ProjectedDepth::count() const {
  int64_t n = 0;
  for (float d : depth) n += d > 0;
  return n;
}

Tensor ProjectedDepth::tensor() const {
  Tensor t = Tensor::zeros({H, W});
  std::copy(depth.begin(), depth.end(), t.data<float>());
  return t;
}

void project_points(const std::vector<LidarPoint>& points, const Mat34& M, double min_depth, double max_depth,
                    ProjectedDepth* into, int64_t index_offset) {
  const double W = double(into->W), H = double(into->H);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double X[4] = {points[k].x, points[k].y, points[k].z, 1.0};
    double r[3];
    for (std::size_t i = 0; i < 3; ++i)
      r[i] = M[4 * i] * X[0] + M[4 * i + 1] * X[1] + M[4 * i + 2] * X[2] + M[4 * i + 3] * X[3];
    const double w = r[2];
    if (!(w >= min_depth && w <= max_depth)) continue;
    const double col = std::floor(r[0] / w + 0.5), row = std::floor(r[1] / w + 0.5);
    if (!(col >= 0 && col < W && row >= 0 && row < H)) continue;
    const std::size_t p = std::size_t(row) * std::size_t(into->W) + std::size_t(col);
    const float d = float(w);
    if (into->depth[p] == 0 || d < into->depth[p]) {
      into->depth[p] = d;
      into->source[p] = index_offset + int64_t(k);
    }
  }
}

ProjectedDepth occlusion_filter(const ProjectedDepth& in, int radius, double margin) {
  ProjectedDepth out = in;
  const int64_t H = in.H, W = in.W, r = radius;
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      const std::size_t p = std::size_t(y * W + x);
      const double d = in.depth[p];
      if (!(d > 0)) continue;
      const double limit = (1.0 - margin) * d;
      bool occluded = false;
      for (int64_t v = std::max<int64_t>(0, y - r); v <= std::min(H - 1, y + r) && !occluded; ++v)
        for (int64_t u = std::max<int64_t>(0, x - r); u <= std::min(W - 1, x + r); ++u) {
          const double q = in.depth[std::size_t(v * W + u)];
          if (q > 0 && q < limit) {
            occluded = true;
            break;
          }
        }
      if (occluded) {
        out.depth[p] = 0;
        out.source[p] = -1;
      }
    }
  return out;
}

LidarImportResult import_lidar(const LidarImportOptions& o) {
  check_options(o);
  const fs::path in(o.input);
  if (!fs::is_directory(in)) throw import_error(o.input + ": not a folder");
  std::string layout = o.layout;
  if (layout == "auto") {
    const bool raw = fs::exists(in / "calib_cam_to_cam.txt") || fs::is_directory(in / "velodyne_points");
    const bool object = fs::is_directory(in / "velodyne") && fs::is_directory(in / "calib");
    if (raw == object)
      throw import_error(o.input + (raw ? ": looks like both layouts; give --layout raw or object"
                                        : ": no known layout (raw: calib_cam_to_cam.txt and <drive>_sync/velodyne_points; "
                                          "object: velodyne/ and calib/)"));
    layout = raw ? "raw" : "object";
  }
  const bool raw = layout == "raw";
  if (!raw && o.ground_truth == "accumulate")
    throw option_error(o.input + ": --ground_truth accumulate needs the OXTS poses of the raw-data layout; the "
                       "object-benchmark layout has none (use --ground_truth holdout or none)");
  if (!raw && !o.drive.empty()) throw option_error("--drive applies only to the raw-data layout");
  if (raw && !o.sequence.empty())
    throw option_error("--sequence applies only to the object-benchmark layout (raw drives keep their names)");
  std::vector<LidarSequence> seqs = raw ? scan_raw(o) : std::vector<LidarSequence>{scan_object(o)};

  LidarImportResult res;
  res.layout = layout;
  res.n_sequences = int64_t(seqs.size());
  const std::string cam = "image_0" + std::to_string(o.camera);
  const bool want_gt = o.ground_truth != "none";
  const fs::path root(o.output);
  std::vector<std::string> l_img, l_sz, l_gt, l_K;
  for (const LidarSequence& seq : seqs) {
    const fs::path base = root / seq.name;
    const std::string rel = seq.name + "/";
    fs::create_directories(base / cam);
    fs::create_directories(base / "proj_depth" / "velodyne_raw" / cam);
    if (want_gt) fs::create_directories(base / "proj_depth" / "groundtruth" / cam);
    fs::create_directories(raw ? base / "intrinsics" : base / "intrinsics" / cam);
    for (const fs::path& d : {base / cam, base / "proj_depth" / "velodyne_raw" / cam,
                              base / "proj_depth" / "groundtruth" / cam, base / "intrinsics", base / "intrinsics" / cam})
      if (fs::is_directory(d)) remove_stale_temps(d.string());

    LidarCalibration cal;
    std::string cam_to_cam;
    Mat4 imu_to_velo = mat4_identity();
    std::map<int64_t, Mat4> poses;  // T_imu→world of the frames accumulation needs
    std::map<int64_t, std::size_t> index_of;
    for (std::size_t i = 0; i < seq.frames.size(); ++i) index_of[seq.frames[i].id] = i;
    if (raw) {
      cam_to_cam = (seq.date_dir / "calib_cam_to_cam.txt").string();
      cal = read_raw_calibration(cam_to_cam, (seq.date_dir / "calib_velo_to_cam.txt").string(), o.camera);
      write_intrinsics_npy((base / "intrinsics" / (cam + ".npy")).string(), cal.K());
      if (o.ground_truth == "accumulate") {
        const fs::path iv = seq.date_dir / "calib_imu_to_velo.txt";
        if (!fs::exists(iv))
          throw import_error(iv.string() + ": file not found; --ground_truth accumulate needs it to move scans "
                             "with the OXTS (IMU) poses");
        imu_to_velo = read_imu_to_velo(iv.string());
        std::vector<OxtsPacket> packets;
        for (const LidarFrame& f : seq.frames) {
          if (!fs::exists(f.oxts))
            throw import_error(f.oxts + ": file not found; --ground_truth accumulate needs the OXTS packet of "
                               "every scan");
          packets.push_back(read_oxts(f.oxts));
        }
        const double scale = mercator_scale(packets.front().lat);
        for (std::size_t i = 0; i < seq.frames.size(); ++i) poses[seq.frames[i].id] = oxts_pose(packets[i], scale);
      }
    }

    std::map<int64_t, std::vector<LidarPoint>> cache;  // scans of the accumulation window
    auto scan_of = [&](const LidarFrame& f) -> const std::vector<LidarPoint>& {
      auto it = cache.find(f.id);
      if (it == cache.end()) it = cache.emplace(f.id, read_velodyne_bin(f.scan)).first;
      return it->second;
    };
    int64_t first_H = -1, first_W = -1;
    for (const LidarFrame& f : seq.frames) {
      if (!fs::exists(f.image)) throw import_error(f.scan + ": no camera image " + f.image);
      if (!raw) {
        if (!fs::exists(f.calib)) throw import_error(f.scan + ": no calibration file " + f.calib);
        cal = read_object_calibration(f.calib, o.camera);
      }
      // Decoded from the bytes that are copied: the decoder checks chunk lengths and CRCs before any size.
      const std::string image_bytes = read_file_bytes(f.image, kMaxImageBytes, "png");
      const Image8 image = decode_png8(f.image, image_bytes);
      const int64_t H = image.H, W = image.W;
      if (raw && cal.width > 0 && (H != cal.height || W != cal.width))
        throw import_error(f.image + " is " + size_str(H, W) + " but " + cam_to_cam + " key 'S_rect_0" +
                           std::to_string(o.camera) + "' says " + size_str(cal.height, cal.width));
      if (raw && first_H < 0) first_H = H, first_W = W;
      if (raw && (H != first_H || W != first_W))
        throw import_error(f.image + " is " + size_str(H, W) + " but the drive's first image is " +
                           size_str(first_H, first_W));
      const Mat34 M = cal.velo_to_image();

      while (!cache.empty() && cache.begin()->first < f.id - o.accumulate) cache.erase(cache.begin());
      const std::vector<LidarPoint>& points = scan_of(f);
      ProjectedDepth sparse(H, W);
      project_points(points, M, o.min_depth, o.max_depth, &sparse);
      ProjectedDepth gt(H, W);
      if (o.ground_truth == "holdout") {
        const Rng rng(o.seed, stream_id("lidar_holdout", uint64_t(crc32(seq.name.data(), seq.name.size())) << 32 ^ uint64_t(f.id)));
        for (std::size_t p = 0; p < sparse.depth.size(); ++p) {
          if (sparse.source[p] < 0 || !(rng.uniform(uint64_t(sparse.source[p])) < o.holdout_fraction)) continue;
          gt.depth[p] = sparse.depth[p], gt.source[p] = sparse.source[p];
          sparse.depth[p] = 0, sparse.source[p] = -1;
        }
      } else if (o.ground_truth == "accumulate") {
        ProjectedDepth all(H, W);
        int64_t offset = 0;
        for (int64_t j = f.id - o.accumulate; j <= f.id + o.accumulate; ++j) {
          auto it = index_of.find(j);
          if (it == index_of.end()) continue;
          const LidarFrame& fj = seq.frames[it->second];
          const std::vector<LidarPoint>& pj = scan_of(fj);
          // X_i = T_velo_i←velo_j X_j, then the frame's projection.
          const Mat34 Mj = j == f.id ? M : mat34_mul(M, velo_to_velo(poses.at(f.id), poses.at(j), imu_to_velo));
          project_points(pj, Mj, o.min_depth, o.max_depth, &all, offset);
          offset += int64_t(pj.size());
        }
        gt = occlusion_filter(all, o.occlusion_radius, o.occlusion_margin);
      }

      const std::string fn = f.stem + ".png";
      write_file_atomic((base / cam / fn).string(), image_bytes);
      write_depth((base / "proj_depth" / "velodyne_raw" / cam / fn).string(), sparse.tensor());
      l_img.push_back(rel + cam + "/" + fn);
      l_sz.push_back(rel + "proj_depth/velodyne_raw/" + cam + "/" + fn);
      res.n_sparse_points += sparse.count();
      if (sparse.count() == 0) ++res.n_frames_without_points;
      if (want_gt) {
        write_depth((base / "proj_depth" / "groundtruth" / cam / fn).string(), gt.tensor());
        l_gt.push_back(rel + "proj_depth/groundtruth/" + cam + "/" + fn);
        res.n_ground_truth_points += gt.count();
      }
      if (raw) {
        l_K.push_back(rel + "intrinsics/" + cam + ".npy");
      } else {
        write_intrinsics_npy((base / "intrinsics" / cam / (f.stem + ".npy")).string(), cal.K());
        l_K.push_back(rel + "intrinsics/" + cam + "/" + f.stem + ".npy");
      }
      ++res.n_frames;
    }
  }
  auto list = [&](const std::string& name, const std::vector<std::string>& v) {
    const std::string file = (root / (o.list_prefix + "_" + name + ".txt")).string();
    write_path_list(file, v);
    res.lists.push_back(file);
  };
  list("image", l_img);
  list("sparse_depth", l_sz);
  list("intrinsics", l_K);
  if (want_gt) list("ground_truth", l_gt);
  return res;
}

}  // namespace mondi::data
