// `mondi import-lidar` on tiny fake KITTI trees (raw-data and object-benchmark layouts) written here:
// hand-computed pixels and depths after the x256 quantisation, the z-buffer, min/max depth, camera 3,
// 2-scan accumulation with an occluded point, holdout disjointness and determinism, every hostile-input
// error, seeded mutations of the .bin and calibration readers, and the command line.
//
// Fake calibration (12x8 image): P_rect_02 = [10 0 6 5; 0 10 4 0; 0 0 1 0.25] (P_rect_03 has -5),
// R_rect_00 = I, [R|T]_velo_to_cam maps velo (x, y, z) to camera (0.5 - y, -z, x), so
//   w = x + 0.25,  u = (10 (0.5 - y) + 6 x + 5) / w,  v = (-10 z + 4 x) / w.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "cli_fixture.h"
#include "data_fixture.h"
#include "engine/crc32.h"
#include "engine/png.h"
#include "engine/rng.h"
#include "train/data/formats.h"
#include "train/data/import_lidar.h"
#include "train/data/kitti_calibration.h"
#include "train/data/kitti_oxts.h"
#include "train/data/path_list.h"

using namespace mondi;
using namespace mondi::data;
using mondi::data::testing::error_of;
using mondi::data::testing::temp_folder;
using mondi::data::testing::test_image;
namespace fs = std::filesystem;

namespace {

using Pts = std::vector<std::array<float, 4>>;

constexpr int kH = 8, kW = 12;
const char* kDate = "2011_01_01";
const char* kDrive = "2011_01_01_drive_0001_sync";

void write_text(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << s;
}

void write_bin(const fs::path& p, const Pts& pts) {
  fs::create_directories(p.parent_path());
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  for (const auto& q : pts) f.write(reinterpret_cast<const char*>(q.data()), 16);
}

void write_png(const fs::path& p, int H, int W) {
  fs::create_directories(p.parent_path());
  write_image(p.string(), test_image(H, W, 3));
}

const std::string kCamToCam =
    "calib_time: 09-Jan-2012 13:57:47\n"
    "corner_dist: 9.950000e-02\n"
    "S_rect_02: 1.200000e+01 8.000000e+00\n"
    "R_rect_00: 1 0 0 0 1 0 0 0 1\n"
    "P_rect_02: 10 0 6 5 0 10 4 0 0 0 1 0.25\n"
    "S_rect_03: 1.200000e+01 8.000000e+00\n"
    "P_rect_03: 10 0 6 -5 0 10 4 0 0 0 1 0.25\n";
const std::string kVeloToCam = "calib_time: 15-Mar-2012 11:37:16\nR: 0 -1 0 0 0 -1 1 0 0\nT: 0.5 0 0\n";
const std::string kImuToVelo = "calib_time: 25-May-2012 16:47:16\nR: 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n";

std::string oxts_line(double lat, double lon, double alt) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g 0 0 0", lat, lon, alt);
  std::string s = buf;
  for (int i = 6; i < 30; ++i) s += " 0";
  return s + "\n";
}

// Raw-data layout <root>/<date>/{calib_*.txt, <drive>/...}; scans[i] is frame i. Returns the date folder.
fs::path make_raw(const fs::path& root, const std::vector<Pts>& scans) {
  const fs::path date = root / kDate, drive = date / kDrive;
  write_text(date / "calib_cam_to_cam.txt", kCamToCam);
  write_text(date / "calib_velo_to_cam.txt", kVeloToCam);
  write_text(date / "calib_imu_to_velo.txt", kImuToVelo);
  // lat 0 (Mercator scale 1): frame i sits i metres east, i.e. i metres along its own x (yaw 0).
  const double metre_of_lon = 180.0 / (std::numbers::pi * 6378137.0);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    char stem[32];
    std::snprintf(stem, sizeof stem, "%010zu", i);
    write_bin(drive / "velodyne_points/data" / (std::string(stem) + ".bin"), scans[i]);
    write_png(drive / "image_02/data" / (std::string(stem) + ".png"), kH, kW);
    write_png(drive / "image_03/data" / (std::string(stem) + ".png"), kH, kW);
    write_text(drive / "oxts/data" / (std::string(stem) + ".txt"), oxts_line(0, double(i) * metre_of_lon, 10));
  }
  return date;
}

const std::string kObjectCalib =
    "P0: 10 0 6 0 0 10 4 0 0 0 1 0\n"
    "P1: 10 0 6 -1 0 10 4 0 0 0 1 0\n"
    "P2: 10 0 6 5 0 10 4 0 0 0 1 0.25\n"
    "P3: 10 0 6 -5 0 10 4 0 0 0 1 0.25\n"
    "R0_rect: 0 -1 0 1 0 0 0 0 1\n"
    "Tr_velo_to_cam: 0 -1 0 0.5 0 0 -1 0 1 0 0 0\n"
    "Tr_imu_to_velo: 1 0 0 0 0 1 0 0 0 0 1 0\n";

// Object-benchmark layout <root>/training/{velodyne,image_2,calib}/NNNNNN.*.
fs::path make_object(const fs::path& root, const Pts& scan) {
  const fs::path d = root / "training";
  write_bin(d / "velodyne/000000.bin", scan);
  write_png(d / "image_2/000000.png", kH, kW);
  write_text(d / "calib/000000.txt", kObjectCalib);
  return d;
}

// Scan 0 of the basic tests (velo coordinates), with its hand-computed projection:
//   F (9.75, -0.15, 0): w = 10,   u = 70/10 = 7,       v = 39/10 = 3.9   -> (row 4, col 7), farther than A
//   A (4.75, 0.5, 0):   w = 5,    u = 33.5/5 = 6.7,    v = 19/5 = 3.8    -> (4, 7), 5 m = 1280
//   B (7.05, 2.5, 0.3): w = 7.3,  u = 27.3/7.3 = 3.74, v = 25.2/7.3 = 3.45 -> (3, 4), floor(7.3·256) = 1868
//   C (-3, 0, 0): behind the camera; D (5, -10, 0): u = 26.7, right of the image; E (150, 0.5, 0): w > 100 m
const Pts kScan0 = {{9.75f, -0.15f, 0, 0.1f}, {4.75f, 0.5f, 0, 0.2f}, {7.05f, 2.5f, 0.3f, 0.3f},
                    {-3, 0, 0, 0}, {5, -10, 0, 0}, {150, 0.5f, 0, 0}};

Image16 png16(const fs::path& p) { return read_png16(p.string()); }
int at(const Image16& im, int row, int col) { return im.px[std::size_t(row * im.W + col)]; }
int nonzero(const Image16& im) { return int(std::count_if(im.px.begin(), im.px.end(), [](uint16_t v) { return v > 0; })); }

LidarImportOptions options(const fs::path& in, const fs::path& out) {
  LidarImportOptions o;
  o.input = in.string();
  o.output = out.string();
  return o;
}

const std::string kSeq = std::string("/") + kDrive;

}  // namespace

TEST_CASE("import-lidar raw layout: hand-computed pixels and quantised depths, z-buffer, lists, intrinsics") {
  const fs::path t = temp_folder("lidar_raw"), out = t / "out";
  const fs::path date = make_raw(t / "in", {kScan0});
  const LidarImportResult r = import_lidar(options(date, out));
  CHECK(r.layout == "raw");
  CHECK(r.n_frames == 1);
  CHECK(r.n_sparse_points == 2);
  CHECK(r.n_frames_without_points == 0);
  const Image16 s = png16(out / kDrive / "proj_depth/velodyne_raw/image_02/0000000000.png");
  REQUIRE(s.H == kH);
  REQUIRE(s.W == kW);
  CHECK(at(s, 4, 7) == 1280);  // A, nearer than F in the same pixel (F comes first in the file)
  CHECK(at(s, 3, 4) == 1868);  // B
  CHECK(nonzero(s) == 2);      // C, D, E dropped
  CHECK(!fs::exists(out / kDrive / "proj_depth/groundtruth"));
  // The image is copied byte for byte.
  const std::string img_in = (date / kDrive / "image_02/data/0000000000.png").string();
  const std::string img_out = (out / kDrive / "image_02/0000000000.png").string();
  std::ifstream a(img_in, std::ios::binary), b(img_out, std::ios::binary);
  CHECK(std::string(std::istreambuf_iterator<char>(a), {}) == std::string(std::istreambuf_iterator<char>(b), {}));
  const Mat3 K = read_intrinsics((out / kDrive / "intrinsics/image_02.npy").string());
  CHECK(K == Mat3{10, 0, 6, 0, 10, 4, 0, 0, 1});
  // Lists: relative to the output folder, index-aligned; no ground-truth list without ground truth.
  const PathList img = read_path_list((out / "kitti_image.txt").string(), out.string());
  const PathList sz = read_path_list((out / "kitti_sparse_depth.txt").string());
  const PathList k = read_path_list((out / "kitti_intrinsics.txt").string());
  REQUIRE(img.size() == 1);
  CHECK(fs::exists(img.paths[0]));
  CHECK(sz.root == out.string());  // found as the folder that holds the list
  CHECK(sz.paths[0] == (out / kDrive / "proj_depth/velodyne_raw/image_02/0000000000.png").string());
  CHECK(k.paths[0] == (out / kDrive / "intrinsics/image_02.npy").string());
  CHECK(!fs::exists(out / "kitti_ground_truth.txt"));

  SUBCASE("--min_depth 6 drops A, so F fills the pixel") {
    LidarImportOptions o = options(date, t / "out_min");
    o.min_depth = 6;
    import_lidar(o);
    const Image16 m = png16(t / "out_min" / kDrive / "proj_depth/velodyne_raw/image_02/0000000000.png");
    CHECK(at(m, 4, 7) == 2560);
    CHECK(at(m, 3, 4) == 1868);
    CHECK(nonzero(m) == 2);
  }
  SUBCASE("--max_depth 7 drops B and F") {
    LidarImportOptions o = options(date, t / "out_max");
    o.max_depth = 7;
    CHECK(import_lidar(o).n_frames_without_points == 0);
    const Image16 m = png16(t / "out_max" / kDrive / "proj_depth/velodyne_raw/image_02/0000000000.png");
    CHECK(at(m, 4, 7) == 1280);
    CHECK(nonzero(m) == 1);
  }
  SUBCASE("--camera 3: P_rect_03 shifts A to u = 23.5/5 = 4.7, column 5") {
    LidarImportOptions o = options(date, t / "out_cam3");
    o.camera = 3;
    import_lidar(o);
    const Image16 m = png16(t / "out_cam3" / kDrive / "proj_depth/velodyne_raw/image_03/0000000000.png");
    CHECK(at(m, 4, 5) == 1280);
    CHECK(fs::exists(t / "out_cam3" / kDrive / "image_03/0000000000.png"));
  }
  SUBCASE("--min_depth 11 leaves the scan without points: counted") {
    LidarImportOptions o = options(date, t / "out_empty");
    o.min_depth = 11;
    CHECK(import_lidar(o).n_frames_without_points == 1);
  }
  SUBCASE("--input may be the drive folder itself") {
    import_lidar(options(date / kDrive, t / "out_drive"));
    CHECK(png16(t / "out_drive" / kDrive / "proj_depth/velodyne_raw/image_02/0000000000.png").px == s.px);
  }
  fs::remove_all(t);
}

TEST_CASE("import-lidar object layout: per-frame calibration with R0_rect applied between [R|T] and P") {
  // R0_rect maps (x, y, z) to (-y, x, z): B's camera point (-2, -0.3, 7.05) becomes (0.3, -2, 7.05):
  //   u = 50.3/7.3 = 6.89, v = 8.2/7.3 = 1.12 -> (1, 7); F (0.65, 0, 9.75) -> (0, 0.65, 9.75): u = 6.35, v = 4.55 -> (5, 6).
  const fs::path t = temp_folder("lidar_object"), out = t / "out";
  const fs::path in = make_object(t / "in", kScan0);
  const LidarImportResult r = import_lidar(options(in, out));
  CHECK(r.layout == "object");
  const Image16 s = png16(out / "training/proj_depth/velodyne_raw/image_02/000000.png");
  CHECK(at(s, 4, 7) == 1280);
  CHECK(at(s, 1, 7) == 1868);
  CHECK(at(s, 5, 6) == 2560);
  CHECK(nonzero(s) == 3);
  CHECK(read_intrinsics((out / "training/intrinsics/image_02/000000.npy").string()) == Mat3{10, 0, 6, 0, 10, 4, 0, 0, 1});
  CHECK(read_path_list((out / "kitti_intrinsics.txt").string()).paths[0] ==
        (out / "training/intrinsics/image_02/000000.npy").string());

  LidarImportOptions o = options(in, t / "out2");
  o.ground_truth = "accumulate";
  const std::string e = error_of([&] { import_lidar(o); });
  CHECK(e.find("--ground_truth accumulate") != std::string::npos);
  CHECK(e.find("object-benchmark layout has none") != std::string::npos);
  fs::remove_all(t);
}

TEST_CASE("import-lidar accumulate: a neighbour's point hidden behind a nearer one is filtered out") {
  // Frame 1 is 1 m ahead, so X_0 = X_1 + (1, 0, 0). In frame 0:
  //   O (7.75, -0.95, -0.1) of scan 1 -> (8.75, -0.95, -0.1): w = 9, u = 72/9 = 8, v = 36/9 = 4 -> (4, 8), next to
  //     A at (4, 7) with 5 m < 0.9 · 9 m: occluded, dropped;
  //   K (4.75, 3.85, 1.7) of scan 1 -> (5.75, 3.85, 1.7): w = 6, u = 6/6 = 1, v = 6/6 = 1 -> (1, 1), 1536, kept.
  const Pts scan0 = {{4.75f, 0.5f, 0, 0}, {7.05f, 2.5f, 0.3f, 0}};
  const Pts scan1 = {{7.75f, -0.95f, -0.1f, 0}, {4.75f, 3.85f, 1.7f, 0}};
  const fs::path t = temp_folder("lidar_accumulate"), out = t / "out";
  const fs::path date = make_raw(t / "in", {scan0, scan1});
  LidarImportOptions o = options(date, out);
  o.ground_truth = "accumulate";
  o.accumulate = 1;
  const LidarImportResult r = import_lidar(o);
  CHECK(r.n_frames == 2);
  const fs::path gt_dir = out / kDrive / "proj_depth/groundtruth/image_02";
  const Image16 g0 = png16(gt_dir / "0000000000.png");
  CHECK(at(g0, 4, 7) == 1280);
  CHECK(at(g0, 3, 4) == 1868);
  CHECK(at(g0, 1, 1) == 1536);
  CHECK(at(g0, 4, 8) == 0);
  CHECK(nonzero(g0) == 3);
  // The sparse input stays the frame's own scan.
  const Image16 s0 = png16(out / kDrive / "proj_depth/velodyne_raw/image_02/0000000000.png");
  CHECK(nonzero(s0) == 2);
  CHECK(at(s0, 1, 1) == 0);
  // In frame 1, A (3.75, 0.5, 0): w = 4, u = 27.5/4 = 6.9 -> (4, 7) hides O (own scan, w = 8, u = 66/8 -> (4, 8)).
  const Image16 g1 = png16(gt_dir / "0000000001.png");
  CHECK(at(g1, 4, 7) == 1024);
  CHECK(at(g1, 4, 8) == 0);
  CHECK(png16(out / kDrive / "proj_depth/velodyne_raw/image_02/0000000001.png").px[4 * kW + 8] == 2048);
  const PathList gl = read_path_list((out / "kitti_ground_truth.txt").string());
  REQUIRE(gl.size() == 2);
  CHECK(gl.paths[1] == (out / kDrive / "proj_depth/groundtruth/image_02/0000000001.png").string());

  SUBCASE("--occlusion_radius 0 (a 1x1 window) keeps O") {
    o.output = (t / "out_r0").string();
    o.occlusion_radius = 0;
    import_lidar(o);
    const Image16 g = png16(t / "out_r0" / kDrive / "proj_depth/groundtruth/image_02/0000000000.png");
    CHECK(at(g, 4, 8) == 2304);
    CHECK(nonzero(g) == 4);
  }
  SUBCASE("without calib_imu_to_velo.txt accumulation is refused, naming the file") {
    fs::remove(date / "calib_imu_to_velo.txt");
    o.output = (t / "out_noimu").string();
    const std::string e = error_of([&] { import_lidar(o); });
    CHECK(e.find("calib_imu_to_velo.txt") != std::string::npos);
  }
  SUBCASE("a missing OXTS packet is named") {
    fs::remove(date / kDrive / "oxts/data/0000000001.txt");
    o.output = (t / "out_nooxts").string();
    const std::string e = error_of([&] { import_lidar(o); });
    CHECK(e.find("0000000001.txt: file not found") != std::string::npos);
  }
  fs::remove_all(t);
}

TEST_CASE("OXTS poses: Mercator scale of the first frame, R = Rz·Ry·Rx, scan-to-scan motion with imu_to_velo") {
  // 0.0001° of longitude at 49° N: cos 49° · 6378137 · 0.0001 · π/180 = 7.3032 m east; 0.0001° of latitude:
  // 6378137 · 0.0001 · π/180 = 11.1320 m north (the Mercator scale cancels the 1/cos of the projection).
  const double s = mercator_scale(49);
  const Mat4 a = oxts_pose({49, 8.4, 100, 0, 0, 0}, s), b = oxts_pose({49.0001, 8.4001, 101, 0, 0, 0}, s);
  CHECK(b[3] - a[3] == doctest::Approx(7.3032).epsilon(1e-4));
  CHECK(b[7] - a[7] == doctest::Approx(11.1320).epsilon(1e-4));
  CHECK(b[11] - a[11] == doctest::Approx(1.0));
  // yaw 90°: the IMU's x axis points north (world y).
  const Mat4 yaw = oxts_pose({0, 0, 0, 0, 0, std::numbers::pi / 2}, 1);
  CHECK(yaw[4] == doctest::Approx(1.0));  // R(1, 0)
  CHECK(std::abs(yaw[0]) < 1e-12);
  // V: X_velo = X_imu + (0.5, 0, 0). Frame j has yaw 90°, frame i yaw 0, same place: velo_j (1.5, 0, 0) ->
  // imu_j (1, 0, 0) -> world (0, 1, 0) -> imu_i (0, 1, 0) -> velo_i (0.5, 1, 0).
  Mat4 V = mat4_identity();
  V[3] = 0.5;
  const Mat4 T = velo_to_velo(oxts_pose({0, 0, 0, 0, 0, 0}, 1), yaw, V);
  const double x = T[0] * 1.5 + T[3], y = T[4] * 1.5 + T[7], z = T[8] * 1.5 + T[11];
  CHECK(x == doctest::Approx(0.5));
  CHECK(y == doctest::Approx(1.0));
  CHECK(std::abs(z) < 1e-12);
  // roll then pitch then yaw: R = Rz(yaw) Ry(pitch) Rx(roll); with pitch 90° the x axis points down.
  const Mat4 pitch = oxts_pose({0, 0, 0, 0, std::numbers::pi / 2, 0}, 1);
  CHECK(pitch[8] == doctest::Approx(-1.0));  // R(2, 0) = -sin(pitch)
  // roll = pitch = 90°: Ry·Rx has first row (0, 1, 0); the other order, Rx·Ry, would have (0, 0, 1).
  const Mat4 both = oxts_pose({0, 0, 0, std::numbers::pi / 2, std::numbers::pi / 2, 0}, 1);
  CHECK(both[1] == doctest::Approx(1.0));
  CHECK(std::abs(both[2]) < 1e-12);
}

TEST_CASE("import-lidar holdout: disjoint from the sparse input, together the whole projection, deterministic") {
  // One point at the centre of every pixel (row, col), depth w = 5 + 0.01 (row·W + col); point k is pixel k.
  Pts scan;
  for (int row = 0; row < kH; ++row)
    for (int col = 0; col < kW; ++col) {
      const double w = 5 + 0.01 * (row * kW + col), z = w - 0.25;
      const double xc = (col * w - 6 * z - 5) / 10, yc = (row * w - 4 * z) / 10;
      scan.push_back({float(z), float(0.5 - xc), float(-yc), 0});
    }
  const fs::path t = temp_folder("lidar_holdout");
  const fs::path date = make_raw(t / "in", {scan});
  auto run = [&](const std::string& name, const std::string& gt, double fraction, uint64_t seed) {
    LidarImportOptions o = options(date, t / name);
    o.ground_truth = gt;
    o.holdout_fraction = fraction;
    o.seed = seed;
    import_lidar(o);
    const fs::path d = t / name / kDrive / "proj_depth";
    return std::pair{png16(d / "velodyne_raw/image_02/0000000000.png"),
                     gt == "none" ? Image16{} : png16(d / "groundtruth/image_02/0000000000.png")};
  };
  const Image16 full = run("none", "none", 0.1, 1).first;
  REQUIRE(nonzero(full) == kH * kW);
  const auto [sparse, gt] = run("h1", "holdout", 0.3, 7);
  const std::string seq = kDrive;
  const Rng rng(7, stream_id("lidar_holdout", uint64_t(crc32(seq.data(), seq.size())) << 32 ^ 0));
  int n_gt = 0;
  for (std::size_t p = 0; p < full.px.size(); ++p) {
    CHECK((sparse.px[p] == 0) != (gt.px[p] == 0));             // disjoint, and nothing lost
    CHECK(std::max(sparse.px[p], gt.px[p]) == full.px[p]);     // same depths as without holdout
    CHECK((gt.px[p] > 0) == (rng.uniform(p) < 0.3));           // counter = point index
    n_gt += gt.px[p] > 0;
  }
  CHECK(n_gt > 10);
  CHECK(n_gt < 50);
  const auto again = run("h2", "holdout", 0.3, 7);
  CHECK(again.first.px == sparse.px);
  CHECK(again.second.px == gt.px);
  CHECK(run("h3", "holdout", 0.3, 8).second.px != gt.px);
  fs::remove_all(t);
}

TEST_CASE("import-lidar hostile input: clear errors naming the file (and key), never a crash") {
  const fs::path t = temp_folder("lidar_hostile");
  int n = 0;
  // Fresh raw tree, then `damage` it; the error must contain every string of `expect`.
  auto raw_error = [&](const std::function<void(const fs::path&)>& damage, const std::vector<std::string>& expect,
                       const std::string& ground_truth = "none") {
    const fs::path root = t / std::to_string(n++), date = make_raw(root / "in", {kScan0, kScan0});
    damage(date);
    LidarImportOptions o = options(date, root / "out");
    o.ground_truth = ground_truth;
    o.accumulate = 1;
    const std::string e = error_of([&] { import_lidar(o); });
    INFO(e);
    CHECK(!e.empty());
    for (const auto& s : expect) CHECK(e.find(s) != std::string::npos);
  };
  const std::string scan1 = std::string(kDrive) + "/velodyne_points/data/0000000001.bin";
  raw_error([&](const fs::path& d) { write_text(d / scan1, std::string(17, 'x')); },
            {"0000000001.bin", "size 17 bytes is not a multiple of 16"});
  raw_error([&](const fs::path& d) { write_bin(d / scan1, {{1, 2, 3, 0}, {std::nanf(""), 0, 0, 0}}); },
            {"0000000001.bin", "point 1 (byte 16) has a non-finite coordinate"});
  raw_error([&](const fs::path& d) { write_bin(d / scan1, {{1, std::numeric_limits<float>::infinity(), 3, 0}}); },
            {"0000000001.bin", "point 0", "non-finite"});
  auto cam_to_cam = [&](const std::string& from, const std::string& to) {
    return [=](const fs::path& d) {
      std::string s = kCamToCam;
      s.replace(s.find(from), from.size(), to);
      write_text(d / "calib_cam_to_cam.txt", s);
    };
  };
  raw_error(cam_to_cam("P_rect_02", "P_rect_12"), {"calib_cam_to_cam.txt", "missing key 'P_rect_02'"});
  raw_error(cam_to_cam("R_rect_00: 1 0 0 0 1 0 0 0 1", "R_rect_00: 1 0 0 0 1 0 0 0"),
            {"calib_cam_to_cam.txt", "key 'R_rect_00' has 8 numbers, expected 9"});
  raw_error(cam_to_cam("0 10 4 0 0 0 1 0.25\nS_rect_03", "0 ten 4 0 0 0 1 0.25\nS_rect_03"),
            {"calib_cam_to_cam.txt", "key 'P_rect_02': not a number 'ten'"});
  raw_error(cam_to_cam("P_rect_02: 10", "P_rect_02: nan"), {"calib_cam_to_cam.txt", "key 'P_rect_02': non-finite"});
  raw_error(cam_to_cam("P_rect_02: 10", "P_rect_02: -10"), {"calib_cam_to_cam.txt", "P_rect_02", "non-positive focal length"});
  raw_error(cam_to_cam("R_rect_00: 1 0 0 0 1 0 0 0 1", "R_rect_00: 1 0 0 0 1 0 0 0 2"),
            {"calib_cam_to_cam.txt", "key 'R_rect_00' is not a rotation matrix"});
  raw_error(cam_to_cam("S_rect_02: 1.200000e+01", "S_rect_02: 1.250000e+01"), {"S_rect_02", "whole numbers"});
  raw_error(cam_to_cam("corner_dist: 9.950000e-02", "corner_dist 9.95"), {"calib_cam_to_cam.txt", "line 2: expected 'key: values'"});
  raw_error(cam_to_cam("corner_dist", "P_rect_02"), {"calib_cam_to_cam.txt", "key 'P_rect_02' appears twice"});
  raw_error([&](const fs::path& d) { write_text(d / "calib_velo_to_cam.txt", "R: 0 -1 0 0 0 -1 1 0 0\n"); },
            {"calib_velo_to_cam.txt", "missing key 'T'"});
  raw_error([&](const fs::path& d) { write_text(d / "calib_velo_to_cam.txt", "R: 0 1 0 0 0 -1 1 0 0\nT: 0 0 0\n"); },
            {"calib_velo_to_cam.txt", "key 'R' is a reflection"});
  raw_error([&](const fs::path& d) { fs::remove(d / "calib_velo_to_cam.txt"); }, {"no calib_velo_to_cam.txt"});
  raw_error([&](const fs::path& d) { write_png(d / kDrive / "image_02/data/0000000001.png", kH, kW - 2); },
            {"0000000001.png is 10x8", "calib_cam_to_cam.txt key 'S_rect_02' says 12x8"});
  raw_error(
      [&](const fs::path& d) {
        write_text(d / "calib_cam_to_cam.txt", "R_rect_00: 1 0 0 0 1 0 0 0 1\nP_rect_02: 10 0 6 5 0 10 4 0 0 0 1 0.25\n");
        write_png(d / kDrive / "image_02/data/0000000001.png", kH - 1, kW);
      },
      {"0000000001.png is 12x7", "the drive's first image is 12x8"});
  raw_error([&](const fs::path& d) { write_text(d / kDrive / "image_02/data/0000000001.png", "\x89PNG\r\n\x1a\nxx"); },
            {"0000000001.png"});
  raw_error([&](const fs::path& d) {  // a PGM under a .png name: copied unchanged it would be mislabelled
    write_text(d / kDrive / "image_02/data/0000000001.png", "P5\n12 8\n255\n" + std::string(96, 'a'));
  }, {"0000000001.png"});
  raw_error([&](const fs::path& d) { fs::remove(d / kDrive / "image_02/data/0000000001.png"); },
            {"0000000001.bin: no camera image", "0000000001.png"});
  raw_error([&](const fs::path& d) { write_text(d / kDrive / "oxts/data/0000000001.txt", "49 8 100\n"); },
            {"0000000001.txt", "at least 6 numbers"}, "accumulate");
  raw_error([&](const fs::path& d) { write_text(d / kDrive / "oxts/data/0000000001.txt", "95 8 100 0 0 0\n"); },
            {"0000000001.txt", "latitude"}, "accumulate");
  raw_error([&](const fs::path& d) { write_text(d / "calib_imu_to_velo.txt", "R: 1 0 0 0 1 0 0 0 1\nT: 0 0\n"); },
            {"calib_imu_to_velo.txt", "key 'T' has 2 numbers, expected 3"}, "accumulate");

  // Object layout: per-frame calibration keys.
  auto object_error = [&](const std::string& from, const std::string& to, const std::string& expect) {
    const fs::path root = t / std::to_string(n++), in = make_object(root / "in", kScan0);
    std::string s = kObjectCalib;
    s.replace(s.find(from), from.size(), to);
    write_text(in / "calib/000000.txt", s);
    const std::string e = error_of([&] { import_lidar(options(in, root / "out")); });
    INFO(e);
    CHECK(e.find("000000.txt") != std::string::npos);
    CHECK(e.find(expect) != std::string::npos);
  };
  object_error("Tr_velo_to_cam", "Tr_velo_cam", "missing key 'Tr_velo_to_cam'");
  object_error("R0_rect: 0 -1 0 1 0 0 0 0 1", "R0_rect: 0 -1 0 1 0 0 0 0 1 0", "key 'R0_rect' has more than 9 numbers");
  object_error("P2: 10 0 6 5 0 10 4 0 0 0 1 0.25", "P2: 10 0 6 5 0 10 4 0 0 1 1 0.25", "intrinsics must be");
  {
    const fs::path root = t / std::to_string(n++), in = make_object(root / "in", kScan0);
    fs::remove(in / "calib/000000.txt");
    CHECK(error_of([&] { import_lidar(options(in, root / "out")); }).find("000000.bin: no calibration file") !=
          std::string::npos);
  }
  // Options and layouts.
  {
    const fs::path in = make_raw(t / "opts", {kScan0});
    LidarImportOptions o = options(in, t / "opts_out");
    o.drive = "nope_sync";
    CHECK(error_of([&] { import_lidar(o); }).find("no drive folder 'nope_sync' (--drive)") != std::string::npos);
    o = options(t / "opts", t / "opts_out");
    CHECK(error_of([&] { import_lidar(o); }).find("no known layout") != std::string::npos);
    o = options(in, t / "opts_out");
    o.max_depth = 300;
    bool option_error = false;
    try {
      import_lidar(o);
    } catch (const OptionError& e) {
      option_error = std::string(e.what()).find("--max_depth") != std::string::npos;
    }
    CHECK(option_error);
  }
  fs::remove_all(t);
}

namespace {

uint64_t splitmix(uint64_t& s) {
  uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Bit flips, truncation, random insertion or overwrite; case i is always the same mutation.
std::string mutate(const std::string& in, uint64_t seed) {
  std::string b = in;
  uint64_t s = seed;
  auto below = [&](std::size_t n) { return n ? std::size_t(splitmix(s) % n) : 0; };
  switch (below(4)) {
    case 0:
      for (std::size_t k = 0, m = 1 + below(4); k < m && !b.empty(); ++k) b[below(b.size())] ^= char(1 << below(8));
      break;
    case 1: b.resize(below(b.size())); break;
    case 2: {
      std::string ins(1 + below(16), '\0');
      for (char& c : ins) c = char(splitmix(s));
      b.insert(below(b.size() + 1), ins);
      break;
    }
    default:
      for (std::size_t at = below(b.size()), m = 1 + below(8), k = 0; k < m && at + k < b.size(); ++k)
        b[at + k] = char(splitmix(s));
  }
  return b;
}

}  // namespace

TEST_CASE("fuzz: mutated .bin scans and calibration files are read correctly or refused naming the file") {
  const fs::path t = temp_folder("lidar_fuzz");
  std::string bin;
  for (const auto& p : kScan0) bin.append(reinterpret_cast<const char*>(p.data()), 16);
  const fs::path bin_path = t / "scan.bin", calib_path = t / "calib.txt";
  write_text(calib_path, kObjectCalib);
  const Mat34 M = read_object_calibration(calib_path.string(), 2).velo_to_image();
  int refused_bin = 0, refused_calib = 0;
  for (uint64_t i = 0; i < 1000; ++i) {
    const std::string m = mutate(bin, i);
    std::ofstream(bin_path, std::ios::binary | std::ios::trunc).write(m.data(), std::streamsize(m.size()));
    try {
      const auto pts = read_velodyne_bin(bin_path.string());
      CHECK(pts.size() * 16 == m.size());
      for (const auto& p : pts) CHECK((std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)));
      // Whatever the points, the projection stays inside the image (ASan would see a stray write).
      ProjectedDepth d(kH, kW);
      project_points(pts, M, 0.1, 100, &d);
      CHECK(d.count() <= int64_t(pts.size()));
    } catch (const std::exception& e) {
      ++refused_bin;
      CHECK(std::string(e.what()).find(bin_path.string()) != std::string::npos);
    }
    const std::string c = mutate(kObjectCalib, i + 1000000);
    std::ofstream(calib_path, std::ios::binary | std::ios::trunc).write(c.data(), std::streamsize(c.size()));
    try {
      const LidarCalibration cal = read_object_calibration(calib_path.string(), 2);
      for (double x : cal.velo_to_image()) CHECK(std::isfinite(x));
      CHECK(cal.K()[0] > 0);
    } catch (const std::exception& e) {
      ++refused_calib;
      CHECK(std::string(e.what()).find(calib_path.string()) != std::string::npos);
    }
  }
  CHECK(refused_bin > 0);
  CHECK(refused_bin < 1000);
  CHECK(refused_calib > 0);
  CHECK(refused_calib < 1000);
  fs::remove_all(t);
}

TEST_CASE("mondi import-lidar on the command line: a raw tree with accumulation, then bad flags and bad data") {
  using namespace mondi::cli_test;
  const fs::path t = work() / "lidar", out = t / "out";
  const Pts scan1 = {{7.75f, -0.95f, -0.1f, 0}, {4.75f, 3.85f, 1.7f, 0}};
  const fs::path date = make_raw(t / "in", {kScan0, scan1});
  const std::string base = "import-lidar --input " + date.string() + " --output " + out.string();
  const std::string o = ok(base + " --ground_truth accumulate --accumulate 1");
  CHECK(o.find("raw layout, 1 sequence(s), 2 frames") != std::string::npos);
  for (const char* l : {"kitti_image.txt", "kitti_sparse_depth.txt", "kitti_intrinsics.txt", "kitti_ground_truth.txt"}) {
    CHECK(count_lines(out / l) == 2);
    for (const auto& p : data::read_path_list((out / l).string(), out.string()).paths) CHECK(fs::exists(p));
  }
  CHECK(at(png16(out / kDrive / "proj_depth/groundtruth/image_02/0000000000.png"), 1, 1) == 1536);

  const std::string help = ok("import-lidar --help");
  for (const char* s : {"--camera", "(default: 2", "--min_depth", "(default: 0.1", "(default: 100", "(default: none",
                        "--accumulate", "(default: 5", "--holdout_fraction", "--occlusion_margin"})
    CHECK(help.find(s) != std::string::npos);

  auto bad_flag = [&](const std::string& flags, const std::string& expect) {
    const Result r = run(base + "_x " + flags);
    INFO(flags << "\n" << r.out);
    CHECK(r.code == 2);
    CHECK(r.out.find(expect) != std::string::npos);
  };
  bad_flag("--camera 4", "--camera");
  bad_flag("--ground_truth dense", "--ground_truth must be none, accumulate or holdout");
  bad_flag("--layout velodyne", "--layout must be auto, raw or object");
  bad_flag("--accumulate 3", "--accumulate applies only with --ground_truth accumulate");
  bad_flag("--seed 3", "--seed applies only with --ground_truth holdout");
  bad_flag("--ground_truth holdout --holdout_fraction 1.5", "--holdout_fraction");
  bad_flag("--min_depth 50 --max_depth 20", "--max_depth must be greater than --min_depth");
  bad_flag("--max_depth nan", "--max_depth");
  bad_flag("--sequence x", "--sequence applies only to the object-benchmark layout");

  write_text(date / kDrive / "velodyne_points/data/0000000001.bin", std::string(33, 'x'));
  const Result r = run(base + "_y");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(r.out.find("mondi import-lidar: ") != std::string::npos);
  CHECK(r.out.find("0000000001.bin: size 33 bytes is not a multiple of 16") != std::string::npos);
}
