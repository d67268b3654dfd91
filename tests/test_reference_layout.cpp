// The released reference code's own dataset layouts, both ways: small fake VOID and KITTI trees with
// the folder and file names its setup scripts write (docs/reference-behaviour.md §VOID layout,
// §KITTI layout), lists relative to the repository root, read unchanged by `mondi teachers`, `train`
// and `eval`, from another working folder, with and without --root. The frames come from
// `mondi synth`, moved to the reference names.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "cli_fixture.h"
#include "model/checkpoint.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"

using namespace mondi;
using namespace mondi::cli_test;

namespace {

// Copies `from` to root/rel (creating folders) and returns rel, the list entry.
std::string place(const fs::path& root, const std::string& from, const std::string& rel) {
  fs::create_directories((root / rel).parent_path());
  fs::copy_file(from, root / rel, fs::copy_options::overwrite_existing);
  return rel;
}

// "<seq>/<kind>/<frame>.png" → {seq, frame}, from a synth path .../data/<seq>/<kind>/<frame>.png.
std::pair<std::string, std::string> seq_frame(const std::string& p) {
  const fs::path f(p);
  return {f.parent_path().parent_path().filename().string(), f.stem().string()};
}

void write_list(const fs::path& file, const std::vector<std::string>& entries) {
  fs::create_directories(file.parent_path());
  data::write_path_list(file.string(), entries);
}

// A constant dense map as a teacher output (a legitimate, if poor, teacher).
void write_teacher(const fs::path& file, int64_t H, int64_t W, double depth) {
  fs::create_directories(file.parent_path());
  data::write_depth(file.string(), Tensor::full({H, W}, depth));
}

// Runs a command with the working folder set to `cwd` (away from every tree).
Result run_in(const fs::path& cwd, const std::string& args) {
  fs::create_directories(cwd);
  return sh("cd '" + cwd.string() + "' && " + bin() + " " + args);
}
std::string ok_in(const fs::path& cwd, const std::string& args) {
  Result r = run_in(cwd, args);
  INFO("mondi " << args << "\n" << r.out);
  REQUIRE(r.code == 0);
  return r.out;
}

}  // namespace

TEST_CASE("reference VOID layout: teachers, train and eval read the setup script's lists unchanged") {
  const fs::path syn = work() / "ref_void_synth", R = work() / "ref_void_repo", elsewhere = work() / "elsewhere";
  ok("synth --output_path " + syn.string() +
     " --seed 3 --n_train 6 --n_val 0 --n_test 2 --height 64 --width 96 --n_points 60 --samples_per_sequence 3 --quiet");
  // void_release keeps sparse depth, validity and ground truth; void_mondi the triplets and K.
  for (const std::string split : {"train", "test"}) {
    const fs::path from = syn / (split == "train" ? "training/void/void_train_" : "testing/void/void_test_");
    std::map<std::string, std::vector<std::string>> lists;
    auto synth_list = [&](const char* what) { return data::read_path_list(from.string() + what + "_60.txt").paths; };
    const auto img = synth_list("image"), sz = synth_list("sparse_depth"), val = synth_list("validity_map"),
               gt = synth_list("ground_truth"), K = synth_list("intrinsics");
    for (std::size_t i = 0; i < img.size(); ++i) {
      const auto [seq, frame] = seq_frame(sz[i]);
      const std::string rel = "/void_1500/data/" + seq + "/";
      lists["image"].push_back(place(R, img[i], "data/void_mondi" + rel + "image/" + frame + ".png"));
      lists["sparse_depth"].push_back(place(R, sz[i], "data/void_release" + rel + "sparse_depth/" + frame + ".png"));
      lists["validity_map"].push_back(place(R, val[i], "data/void_release" + rel + "validity_map/" + frame + ".png"));
      lists["ground_truth"].push_back(place(R, gt[i], "data/void_release" + rel + "ground_truth/" + frame + ".png"));
      lists["intrinsics"].push_back(place(R, K[i], "data/void_mondi" + rel + "K.npy"));
    }
    const std::string dir = split == "train" ? "training/void/void_train_" : "testing/void/void_test_";
    for (const auto& [what, entries] : lists) write_list(R / (dir + what + "_1500.txt"), entries);
  }
  const std::string tr = (R / "training/void/void_train_").string(), te = (R / "testing/void/void_test_").string();

  // Teachers: outputs at the reference's teacher_output/<model>/<seq>/<ts>.png, lists named as it names them.
  for (const std::string split : {"train", "test"}) {
    const std::string l = split == "train" ? tr : te;
    ok_in(elsewhere, "teachers --method nearest geodesic --image_path " + l + "image_1500.txt --sparse_depth_path " + l +
                         "sparse_depth_1500.txt --intrinsics_path " + l + "intrinsics_1500.txt --output_path " +
                         (R / "data/void_mondi/void_1500/teacher_output").string() + " --output_list_prefix " + l +
                         "teacher_output_1500");
  }
  const data::PathList sz = data::read_path_list(tr + "sparse_depth_1500.txt");
  const data::PathList nearest = data::read_path_list(tr + "teacher_output_1500-nearest.txt");
  CHECK(fs::path(nearest.root) == fs::path(sz.root));  // both found two levels above training/void/
  std::ifstream first(tr + "teacher_output_1500-nearest.txt");
  std::string line;
  std::getline(first, line);
  const auto [seq, frame] = seq_frame(sz.paths[0]);
  CHECK(line == "data/void_mondi/void_1500/teacher_output/nearest/" + seq + "/" + frame + ".png");
  CHECK(fs::exists(R / line));
  CHECK_FALSE(fs::exists(elsewhere / "data"));  // nothing written relative to the working folder

  // Train on the reference lists: without --root (found from the lists) and with it.
  const std::string lists = " --train_image0_path " + tr + "image_1500.txt --train_sparse_depth0_path " + tr +
                            "sparse_depth_1500.txt --train_intrinsics0_path " + tr +
                            "intrinsics_1500.txt --train_teacher_output0_paths " + tr +
                            "teacher_output_1500-nearest.txt " + tr + "teacher_output_1500-geodesic.txt" +
                            " --val_image_path " + te + "image_1500.txt --val_sparse_depth_path " + te +
                            "sparse_depth_1500.txt --val_intrinsics_path " + te + "intrinsics_1500.txt" +
                            " --val_ground_truth_path " + te + "ground_truth_1500.txt";
  const std::string small = " --n_height 64 --n_width 96 --n_batch 2 --min_pool_sizes_sparse_to_dense_pool 5 7"
                            " --max_pool_sizes_sparse_to_dense_pool 9 --max_steps 2 --n_checkpoint 2 --n_summary 0 --quiet";
  const fs::path run_a = work() / "ref_void_run_a", run_b = work() / "ref_void_run_b";
  ok_in(elsewhere, "train" + lists + small + " --checkpoint_path " + run_a.string());
  ok_in(elsewhere, "train" + lists + small + " --root " + R.string() + " --checkpoint_path " + run_b.string());
  CHECK(model::load_checkpoint((run_a / "last.mondi").string()).meta.at("step") == "2");
  CHECK(fs::exists(run_b / "last.mondi"));
  // --root pointing elsewhere: the error names the list, the entry and the root.
  Result r = run_in(elsewhere, "train" + lists + small + " --root " + elsewhere.string() + " --checkpoint_path " +
                                   (work() / "ref_void_run_c").string());
  CHECK(r.code != 0);
  CHECK(r.out.find("void_train_image_1500.txt:1") != std::string::npos);
  CHECK(r.out.find("does not exist under the root " + elsewhere.string() + " (given by --root)") != std::string::npos);

  // Eval: the teacher list and the checkpoint, against the reference ground-truth list.
  std::string out = ok_in(elsewhere, "eval --prediction_path " + te + "teacher_output_1500-nearest.txt --ground_truth_path " +
                                         te + "ground_truth_1500.txt");
  CHECK(out.find("void_test_teacher_output_1500-nearest.txt") != std::string::npos);
  out = ok_in(elsewhere, "eval --checkpoint " + (run_a / "last.mondi").string() + " --image_path " + te +
                             "image_1500.txt --sparse_depth_path " + te + "sparse_depth_1500.txt --intrinsics_path " + te +
                             "intrinsics_1500.txt --ground_truth_path " + te + "ground_truth_1500.txt");
  CHECK(out.find("last.mondi") != std::string::npos);
}

TEST_CASE("reference KITTI layout: stereo training and validation read the setup script's lists unchanged") {
  const fs::path syn = work() / "ref_kitti_synth", R = work() / "ref_kitti_repo", elsewhere = work() / "elsewhere";
  ok("synth --mode kitti --output_path " + syn.string() +
     " --seed 5 --n_train 4 --n_val 2 --n_test 0 --height 64 --width 208 --samples_per_sequence 2 --quiet");
  const std::string date = "2011_09_26";
  const std::string dc = "data/kitti_depth_completion/", dcm = "data/kitti_depth_completion_mondi/";
  int64_t H = 0, W = 0;
  for (const std::string side : {"left", "right"}) {
    const std::string cam = side == "left" ? "image_02" : "image_03";
    auto synth_list = [&](const char* what) {
      return data::read_path_list((syn / ("training/kitti/kitti_train_" + std::string(what) + "_" + side + ".txt")).string()).paths;
    };
    const auto img = synth_list("images"), sz = synth_list("sparse_depth"), gt = synth_list("ground_truth"),
               K = synth_list("intrinsics"), fb = synth_list("focal_length_baseline");
    std::map<std::string, std::vector<std::string>> lists;
    for (std::size_t i = 0; i < img.size(); ++i) {
      const std::string drive = fs::path(img[i]).parent_path().parent_path().filename().string();
      const std::string f = fs::path(img[i]).filename().string();
      lists["images"].push_back(place(R, img[i], dcm + "train_val_split/image_triplet/train/" + drive + "/" + cam + "/" + f));
      const std::string sparse_rel = "train_val_split/sparse_depth/train/" + drive + "/proj_depth/velodyne_raw/" + cam + "/" + f;
      lists["sparse_depth"].push_back(place(R, sz[i], dc + sparse_rel));
      lists["ground_truth"].push_back(place(
          R, gt[i], dc + "train_val_split/ground_truth/train/" + drive + "/proj_depth/groundtruth/" + cam + "/" + f));
      lists["intrinsics"].push_back(place(R, K[i], dcm + "data/" + date + "/intrinsics_" + side + ".npy"));
      lists["focal_length_baseline"].push_back(place(R, fb[i], dcm + "data/" + date + "/focal_length_baseline_" + side + ".npy"));
      // Teacher maps where the setup script puts them: kitti_depth_completion → …_mondi, sparse_depth → teacher_output/<model>.
      const Tensor z = data::read_depth(sz[i]);
      H = z.dim(0), W = z.dim(1);
      for (const auto& [model, depth] : std::map<std::string, double>{{"enet", 12.0}, {"nlspn", 20.0}}) {
        std::string t = dcm + sparse_rel;
        t.replace(t.find("sparse_depth"), 12, "teacher_output/" + model);
        write_teacher(R / t, H, W, depth);
        lists["teacher_output_" + side + "-" + model].push_back(t);
      }
    }
    for (const auto& [what, entries] : lists) {
      const bool teacher = what.rfind("teacher_output", 0) == 0;
      write_list(R / ("training/kitti/kitti_train_nonstatic_" + what + (teacher ? "" : "_" + side) + ".txt"), entries);
    }
  }
  {  // validation: val_selection_cropped-style single frames with .npy intrinsics
    std::map<std::string, std::vector<std::string>> lists;
    auto synth_list = [&](const char* what) {
      return data::read_path_list((syn / ("validation/kitti/kitti_val_" + std::string(what) + ".txt")).string()).paths;
    };
    const auto img = synth_list("image"), sz = synth_list("sparse_depth"), gt = synth_list("ground_truth"),
               K = synth_list("intrinsics");
    for (std::size_t i = 0; i < img.size(); ++i) {
      const std::string name = date + "_drive_0002_sync_" + fs::path(img[i]).stem().string() + "_image_02";
      lists["image"].push_back(place(R, img[i], dc + "validation/image/" + name + ".png"));
      lists["sparse_depth"].push_back(place(R, sz[i], dc + "validation/sparse_depth/" + name + ".png"));
      lists["ground_truth"].push_back(place(R, gt[i], dc + "validation/ground_truth/" + name + ".png"));
      lists["intrinsics"].push_back(place(R, K[i], dcm + "validation/intrinsics/" + name + ".npy"));
    }
    for (const auto& [what, entries] : lists) write_list(R / ("validation/kitti/kitti_val_" + what + ".txt"), entries);
  }
  const std::string k = (R / "training/kitti/kitti_train_nonstatic_").string(), v = (R / "validation/kitti/kitti_val_").string();
  auto cam = [&](int c) { return kitti_camera_flags(k, c, {"enet", "nlspn"}); };
  const fs::path run = work() / "ref_kitti_run";
  ok_in(elsewhere, "train --dataset kitti --supervision_types monocular stereo" + cam(0) + cam(1) + " --val_image_path " + v +
                       "image.txt --val_sparse_depth_path " + v + "sparse_depth.txt --val_intrinsics_path " + v +
                       "intrinsics.txt --val_ground_truth_path " + v + "ground_truth.txt" +
                       " --n_height 64 --n_width 208 --n_batch 2 --min_pool_sizes_sparse_to_dense_pool 5 7"
                       " --max_pool_sizes_sparse_to_dense_pool 9 --max_steps 2 --n_checkpoint 2 --n_summary 0 --quiet"
                       " --checkpoint_path " + run.string());
  CHECK(model::load_checkpoint((run / "last.mondi").string()).meta.at("step") == "2");
  // Teachers and eval on the validation lists.
  ok_in(elsewhere, "teachers --method nearest --image_path " + v + "image.txt --sparse_depth_path " + v +
                       "sparse_depth.txt --output_path " + (work() / "ref_kitti_teachers").string() +
                       " --output_list_prefix " + v + "teacher_output");
  const std::string out = ok_in(elsewhere, "eval --range kitti --prediction_path " + v +
                                               "teacher_output-nearest.txt --ground_truth_path " + v + "ground_truth.txt");
  CHECK(out.find("kitti_val_teacher_output-nearest.txt") != std::string::npos);
  CHECK(out.find(" 2 ") != std::string::npos);  // both validation frames scored
}
