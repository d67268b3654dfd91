#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "data_fixture.h"
#include "engine/npy.h"
#include "engine/png.h"
#include "train/data/dataset.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"

using namespace mondi;
using namespace mondi::data;
using namespace mondi::data::testing;
namespace fs = std::filesystem;

static void write_text(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::trunc);
  f << s;
}

static bool same(const Tensor& a, const Tensor& b) { return a.shape() == b.shape() && a.to_vector() == b.to_vector(); }

TEST_CASE("path lists: one path per line, '#' comments, no blank line inside, resolve against the root") {
  auto dir = temp_folder("pathlist");
  write_text(dir / "list.txt", "# comment\na/b.png\r\n/abs/c.png\n  d.png \t\n\n \n");
  PathList l = read_path_list((dir / "list.txt").string(), "/root", Entries::MayBeMissing);
  REQUIRE(l.size() == 3);
  CHECK(l.paths[0] == "/root/a/b.png");
  CHECK(l.paths[1] == "/abs/c.png");
  CHECK(l.paths[2] == "/root/d.png");
  CHECK(l.where(2) == (dir / "list.txt").string() + ":4");

  // A blank line with entries after it used to end the list silently (the reference's rule).
  write_text(dir / "gap.txt", "a.png\nb.png\n\nc.png\nd.png\n");
  std::string gap = error_of([&] { read_path_list((dir / "gap.txt").string()); });
  CHECK(gap.find("gap.txt:3: blank line inside the list") != std::string::npos);
  write_text(dir / "nul.txt", std::string("a.png\n\0b.png\n", 13));
  CHECK(error_of([&] { read_path_list((dir / "nul.txt").string()); }).find("binary data") != std::string::npos);
  CHECK_THROWS(write_path_list((dir / "bad.txt").string(), {"#x.png"}));
  CHECK_THROWS(write_path_list((dir / "bad.txt").string(), {" x.png"}));
  PathList rel = read_path_list((dir / "list.txt").string(), "", Entries::MayBeMissing);
  CHECK(rel.paths[0] == (dir / "a/b.png").string());  // nothing exists: the list's own folder

  write_path_list((dir / "out.txt").string(), {"x.png", "y/z.png"});
  CHECK(read_path_list((dir / "out.txt").string(), "", Entries::MayBeMissing).paths ==
        std::vector<std::string>{(dir / "x.png").string(), (dir / "y/z.png").string()});

  std::string e = error_of([&] { read_path_list((dir / "missing.txt").string()); });
  CHECK(e.find("missing.txt") != std::string::npos);
  CHECK(e.find("not found") != std::string::npos);
  write_text(dir / "empty.txt", "# only a comment\n\n");
  e = error_of([&] { read_path_list((dir / "empty.txt").string()); });
  CHECK(e.find("empty.txt: no entries") != std::string::npos);

  PathList two = read_path_list((dir / "out.txt").string(), "", Entries::MayBeMissing);
  e = error_of([&] { check_aligned(l, two); });
  CHECK(e.find("out.txt has 2 entries") != std::string::npos);
  CHECK(e.find("list.txt:4") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("image triplets split into [t-d | t | t+d] and round-trip exactly") {
  auto dir = temp_folder("triplet");
  Tensor a = test_image(5, 7, 1), b = test_image(5, 7, 2), c = test_image(5, 7, 3);
  auto p = (dir / "t.png").string();
  write_image_triplet(p, a, b, c);
  Image8 raw = read_png8(p);
  CHECK(raw.W == 21);
  CHECK(raw.H == 5);
  CHECK(float(raw.px[3 * 7]) == b.data<float>()[0]);  // row 0, column 7 = first pixel of I_t
  ImageTriplet t = read_image_triplet(p);
  CHECK(same(t.prev, a));
  CHECK(same(t.cur, b));
  CHECK(same(t.next, c));

  write_image((dir / "odd.png").string(), test_image(4, 8, 9));
  std::string e = error_of([&] { read_image_triplet((dir / "odd.png").string()); });
  CHECK(e.find("odd.png") != std::string::npos);
  CHECK(e.find("not divisible by 3") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("depth, validity, intrinsics, focal-baseline and pose files round-trip") {
  auto dir = temp_folder("formats");
  Tensor z = test_depth(9, 11, 5, 0.3);
  write_depth((dir / "z.png").string(), z);
  CHECK(same(read_depth((dir / "z.png").string()), z));  // multiples of 1/256 survive exactly
  write_validity((dir / "v.png").string(), validity_from_depth(z));
  Image16 vraw = read_png16((dir / "v.png").string());
  for (std::size_t i = 0; i < vraw.px.size(); ++i) CHECK((vraw.px[i] == 0 || vraw.px[i] == 256));
  CHECK(same(read_validity((dir / "v.png").string()), validity_from_depth(z)));

  Mat3 K = {570.342, 0, 320, 0, 570.5, 240.25, 0, 0, 1};
  write_intrinsics_npy((dir / "K.npy").string(), K);
  Tensor Kt = load_npy((dir / "K.npy").string());
  CHECK(Kt.shape() == Shape{3, 3});
  Mat3 Kn = read_intrinsics((dir / "K.npy").string());
  for (int i = 0; i < 9; ++i) CHECK(Kn[i] == double(float(K[i])));
  write_intrinsics_txt((dir / "K.txt").string(), K);
  CHECK(read_intrinsics((dir / "K.txt").string()) == K);
  write_text(dir / "K9.txt", "520.9 0 325.1 0 521.0 249.7 0 0 1");  // KITTI style: 9 numbers on a line
  CHECK(read_intrinsics((dir / "K9.txt").string())[5] == 249.7);
  write_text(dir / "K8.txt", "1 0 0 0 1 0 0 0");
  std::string e = error_of([&] { read_intrinsics((dir / "K8.txt").string()); });
  CHECK(e.find("K8.txt") != std::string::npos);
  CHECK(e.find("found 8") != std::string::npos);
  write_text(dir / "Kbad.txt", "1 0 0 0 1 0 0 0 x");
  e = error_of([&] { read_intrinsics((dir / "Kbad.txt").string()); });
  CHECK(e.find("not a number: 'x'") != std::string::npos);

  write_focal_baseline((dir / "fb.npy").string(), {721.5377, 0.5372});
  auto fb = read_focal_baseline((dir / "fb.npy").string());
  CHECK(fb[0] == double(721.5377f));
  CHECK(fb[1] == double(0.5372f));

  RelativePoses p{mat4_identity(), mat4_identity()};
  double c = std::cos(0.1), s = std::sin(0.1);
  p.to_prev = {c, -s, 0, 0.1, s, c, 0, -0.2, 0, 0, 1, 0.3, 0, 0, 0, 1};
  p.to_next = mat4_rigid_inverse(p.to_prev);
  write_pose_file((dir / "pose.txt").string(), p);
  RelativePoses q = read_pose_file((dir / "pose.txt").string());
  CHECK(q.to_prev == p.to_prev);
  CHECK(q.to_next == p.to_next);
  Mat4 I = mat4_mul(q.to_prev, q.to_next);
  for (int i = 0; i < 16; ++i) CHECK(I[i] == doctest::Approx(mat4_identity()[i]).epsilon(1e-12));
  write_text(dir / "badpose.txt", "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1  1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 2");
  e = error_of([&] { read_pose_file((dir / "badpose.txt").string()); });
  CHECK(e.find("T_{t->t+1} is not a rigid transform") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("dataset loads every field of a VOID-layout sample") {
  TinySet s = make_tiny_set("ds_void", 3, 6, 8, 2, false);
  Dataset ds(tiny_config(s, false));
  CHECK(ds.size() == 3);
  CHECK(ds.n_teachers() == 2);
  CHECK_FALSE(ds.stereo());
  Sample x = ds.load(1);
  CHECK(x.index == 1);
  CHECK(x.has_triplet());
  CHECK(same(x.image_prev, test_image(6, 8, 3)));
  CHECK(same(x.image, test_image(6, 8, 4)));
  CHECK(same(x.image_next, test_image(6, 8, 5)));
  CHECK_FALSE(x.image_stereo.defined());
  CHECK(same(x.sparse_depth, test_depth(6, 8, 1, 0.2)));
  CHECK(same(x.validity, validity_from_depth(x.sparse_depth)));
  CHECK(same(x.ground_truth, test_depth(6, 8, 1001, 0.7)));
  REQUIRE(x.teachers.shape() == Shape{2, 6, 8});
  Tensor t1 = test_depth(6, 8, 2002, 1.0);  // sample 1, teacher m = 1: seed 1 + 2000 + m
  std::vector<double> tv = x.teachers.to_vector();
  CHECK(std::vector<double>(tv.begin() + 48, tv.end()) == t1.to_vector());
  CHECK(x.K[0] == 101.0);
  CHECK(x.K[2] == 4.25);
  CHECK(x.K[5] == 2.5);
  CHECK(x.focal_baseline[0] == 101.0);
  CHECK(x.has_pose);
  CHECK(x.T_to_prev[3] == doctest::Approx(0.02));
  CHECK(x.T_to_next[11] == doctest::Approx(-0.04));

  DatasetConfig cv = tiny_config(s, false);
  cv.load_validity_maps = true;
  CHECK(same(Dataset(cv).load(2).validity, validity_from_depth(test_depth(6, 8, 2, 0.2))));
  fs::remove_all(s.dir);
}

TEST_CASE("KITTI stereo: stream 1 uses the right camera as 0 and the left image as stereo partner") {
  TinySet s = make_tiny_set("ds_kitti", 2, 5, 6, 1, true);
  Dataset ds(tiny_config(s, true));
  CHECK(ds.stereo());
  Sample l = ds.load(1, 0), r = ds.load(1, 1);
  CHECK(same(l.image, test_image(5, 6, 4)));
  CHECK(same(l.image_stereo, test_image(5, 6, 3 * 101 + 1)));
  CHECK(same(r.image, test_image(5, 6, 3 * 101 + 1)));
  CHECK(same(r.image_stereo, test_image(5, 6, 4)));
  CHECK(same(r.sparse_depth, test_depth(5, 6, 101, 0.2)));
  CHECK(r.K[0] == 101.0);  // right intrinsics come from the K.txt list
  CHECK(r.stream == 1);
  fs::remove_all(s.dir);
}

TEST_CASE("path lists: the dataset root is --root, else the list's folder or the nearest folder above it") {
  auto dir = temp_folder("list_root");
  fs::create_directories(dir / "data/seq/image");
  fs::create_directories(dir / "training/void");
  write_text(dir / "data/seq/image/0.png", "x");
  write_text(dir / "data/seq/image/1.png", "x");
  // Beside the data (import-rgbd, simulate-sparse): the list's own folder.
  write_text(dir / "data/beside.txt", "seq/image/0.png\nseq/image/1.png\n");
  PathList a = read_path_list((dir / "data/beside.txt").string());
  CHECK(a.root == (dir / "data").string());
  CHECK(a.root_rule == "the folder holding the list");
  CHECK(a.paths[1] == (dir / "data/seq/image/1.png").string());
  // The reference layout: training/void/*.txt relative to the folder two levels up.
  write_text(dir / "training/void/void_train_image.txt", "data/seq/image/0.png\ndata/seq/image/1.png\n");
  PathList b = read_path_list((dir / "training/void/void_train_image.txt").string());
  CHECK(fs::path(b.root) == fs::absolute(dir).lexically_normal());
  CHECK(b.root_rule == "the nearest folder above the list that holds its first entry");
  CHECK(fs::path(b.paths[0]) == fs::absolute(dir).lexically_normal() / "data/seq/image/0.png");
  // --root wins, and every entry must exist under it.
  std::string e = error_of([&] { read_path_list((dir / "training/void/void_train_image.txt").string(), (dir / "data").string()); });
  CHECK(e.find("void_train_image.txt:1: data/seq/image/0.png does not exist under the root " + (dir / "data").string() +
               " (given by --root)") != std::string::npos);
  // A later entry that is missing names its line, the root and how it was found.
  write_text(dir / "training/void/gap.txt", "data/seq/image/0.png\ndata/seq/image/7.png\n");
  e = error_of([&] { read_path_list((dir / "training/void/gap.txt").string()); });
  CHECK(e.find("gap.txt:2: data/seq/image/7.png does not exist under the root") != std::string::npos);
  CHECK(e.find("(the nearest folder above the list") != std::string::npos);
  CHECK(e.find("pass --root with the folder") != std::string::npos);
  // Entries relative to the current folder only: the hint says so.
  const fs::path cwd = fs::current_path();
  fs::current_path(dir / "data");
  write_text(dir / "training/elsewhere.txt", "seq/image/0.png\n");
  e = error_of([&] { read_path_list((dir / "training/elsewhere.txt").string()); });
  fs::current_path(cwd);
  CHECK(e.find("it exists relative to the current folder: pass --root .") != std::string::npos);
  // Absolute entries need no root.
  write_text(dir / "training/abs.txt", (dir / "data/seq/image/0.png").string() + "\n");
  CHECK(read_path_list((dir / "training/abs.txt").string()).paths[0] == (dir / "data/seq/image/0.png").string());
  fs::remove_all(dir);
}

TEST_CASE("dataset errors name the file and the list line") {
  TinySet s = make_tiny_set("ds_errors", 3, 6, 8, 1, false);
  namespace fs = std::filesystem;

  SUBCASE("missing file") {
    fs::remove(s.dir / "cam0/2_gt.png");
    std::string e = error_of([&] { Dataset ds(tiny_config(s, false)); });
    CHECK(e.find("cam0_ground_truth.txt:3") != std::string::npos);
    CHECK(e.find("cam0/2_gt.png does not exist under the root") != std::string::npos);
    DatasetConfig c = tiny_config(s, false);
    c.check_files_exist = false;
    Dataset lazy(c);
    e = error_of([&] { lazy.load(2); });
    CHECK(e.find("cam0_ground_truth.txt:3") != std::string::npos);
    CHECK(e.find("2_gt.png: file not found") != std::string::npos);
  }
  SUBCASE("unequal lists") {
    write_path_list(s.left.teachers[0], {"cam0/0_teacher0.png", "cam0/1_teacher0.png"});
    std::string e = error_of([&] { Dataset ds(tiny_config(s, false)); });
    CHECK(e.find("cam0_teacher0.txt has 2 entries") != std::string::npos);
    CHECK(e.find("cam0_image.txt has 3") != std::string::npos);
    CHECK(e.find("cam0_image.txt:3") != std::string::npos);
  }
  SUBCASE("wrong size") {
    write_depth((s.dir / "cam0/1_sparse.png").string(), test_depth(6, 9, 1, 0.2));
    std::string e = error_of([&] { Dataset(tiny_config(s, false)).load(1); });
    CHECK(e.find("cam0_sparse_depth.txt:2") != std::string::npos);
    CHECK(e.find("1_sparse.png is 6x9") != std::string::npos);
    CHECK(e.find("is 6x8") != std::string::npos);
  }
  SUBCASE("8-bit depth PNG") {
    write_image((s.dir / "cam0/0_teacher0.png").string(), test_image(6, 8, 1));
    std::string e = error_of([&] { Dataset(tiny_config(s, false)).load(0); });
    CHECK(e.find("cam0_teacher0.txt:1") != std::string::npos);
    CHECK(e.find("0_teacher0.png") != std::string::npos);
    CHECK(e.find("expected a 16-bit single-channel PNG, got 8-bit") != std::string::npos);
  }
  SUBCASE("corrupt triplet") {
    write_text(s.dir / "cam0/1_image.png", "garbage");
    std::string e = error_of([&] { Dataset(tiny_config(s, false)).load(1); });
    CHECK(e.find("cam0_image.txt:2") != std::string::npos);
    CHECK(e.find("not a PNG") != std::string::npos);
  }
  SUBCASE("required list absent") {
    DatasetConfig c = tiny_config(s, false);
    c.stream0.intrinsics.clear();
    CHECK(error_of([&] { Dataset ds(c); }) == "dataset stream 0: no intrinsics list given");
  }
  fs::remove_all(s.dir);
}

TEST_CASE("reference list names") {
  StreamLists v = void_reference_lists("/repo", "train", 1500, {"kbnet_void", "fusionnet_void"});
  CHECK(v.image == "/repo/training/void/void_train_image_1500.txt");
  CHECK(v.intrinsics == "/repo/training/void/void_train_intrinsics_1500.txt");
  CHECK(v.teachers[1] == "/repo/training/void/void_train_teacher_output_1500-fusionnet_void.txt");
  CHECK(void_reference_lists("/repo", "test", 500).ground_truth == "/repo/testing/void/void_test_ground_truth_500.txt");
  CHECK_THROWS_AS(void_reference_lists("/repo", "val", 1500), std::invalid_argument);
  DatasetConfig k = kitti_reference_train("/r", true, {"nlspn"});
  CHECK(k.stream0.image == "/r/training/kitti/kitti_train_nonstatic_images_left.txt");
  REQUIRE(k.stream1);
  CHECK(k.stream1->focal_length_baseline == "/r/training/kitti/kitti_train_nonstatic_focal_length_baseline_right.txt");
  CHECK(k.stream1->teachers[0] == "/r/training/kitti/kitti_train_nonstatic_teacher_output_right-nlspn.txt");
  DatasetConfig kv = kitti_reference_val("/r", {"enet"});
  CHECK(kv.stream0.sparse_depth == "/r/validation/kitti/kitti_val_sparse_depth.txt");
  CHECK(kv.stream0.teachers[0] == "/r/validation/kitti/kitti_val_teacher_output-enet.txt");
  CHECK_FALSE(kv.triplets);
}
