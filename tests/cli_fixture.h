#pragma once
// Helpers for the tests that drive the built `mondi` binary (MONDI_BIN) the way a user does: run a
// command and capture its output, a per-process work folder, and a tiny VOID-style data set with
// teachers and one short training run, each made once on first use.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace mondi::cli_test {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;  // stdout and stderr, interleaved
};

// Runs a shell command line (stderr merged into the output).
inline Result sh(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
  return r;
}

// The binary quoted for a shell command line.
inline std::string bin() { return std::string("'") + MONDI_BIN + "'"; }

// Runs `mondi <args>`.
inline Result run(const std::string& args) { return sh(bin() + " " + args); }

// Runs a command that must succeed; on failure the test prints its output.
inline std::string ok(const std::string& args) {
  Result r = run(args);
  INFO("mondi " << args << "\n" << r.out);
  REQUIRE(r.code == 0);
  return r.out;
}

inline int count_lines(const std::filesystem::path& f) {
  std::ifstream in(f);
  int n = 0;
  for (std::string l; std::getline(in, l);) n += !l.empty();
  return n;
}

// A per-process folder, removed at exit unless MONDI_KEEP_TEST_FILES is set (to look at the outputs).
struct WorkDir {
  fs::path path = fs::temp_directory_path() / ("mondi_test_cli_" + std::to_string(::getpid()));
  WorkDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~WorkDir() {
    std::error_code ec;
    if (!std::getenv("MONDI_KEEP_TEST_FILES")) fs::remove_all(path, ec);
  }
};

inline const std::filesystem::path& work() {
  static const WorkDir w;
  return w.path;
}

// VOID-style: 6 training triplets at 64x96 with 60 points; teachers from a nested 30-point subset.
inline const std::filesystem::path& void_set() {
  static const fs::path d = [] {
    const fs::path d = work() / "void";
    ok("synth --output_path " + d.string() +
       " --seed 4 --n_train 6 --n_val 2 --n_test 2 --height 64 --width 96 --n_points 30 60 "
       "--samples_per_sequence 3 --quiet");
    for (const char* split : {"training/void/void_train", "testing/void/void_test"}) {
      const std::string s = (d / split).string();
      ok("teachers --method nearest geodesic --image_path " + s + "_image_30.txt --sparse_depth_path " + s +
         "_sparse_depth_30.txt --intrinsics_path " + s + "_intrinsics_30.txt --output_path " + s + "_teachers" +
         " --output_list_prefix " + s + "_teacher_output_60");
    }
    return d;
  }();
  return d;
}

inline std::string void_train_flags(const std::filesystem::path& out) {
  const std::string tr = (void_set() / "training/void/void_train").string();
  const std::string va = (void_set() / "validation/void/void_val").string();
  return "--train_image0_path " + tr + "_image_60.txt --train_sparse_depth0_path " + tr +
         "_sparse_depth_60.txt --train_intrinsics0_path " + tr + "_intrinsics_60.txt --train_pose0_path " + tr +
         "_pose_60.txt --use_given_pose --train_teacher_output0_paths " + tr + "_teacher_output_60-nearest.txt " + tr +
         "_teacher_output_60-geodesic.txt --val_image_path " + va + "_image_60.txt --val_sparse_depth_path " + va +
         "_sparse_depth_60.txt --val_intrinsics_path " + va + "_intrinsics_60.txt --val_ground_truth_path " + va +
         "_ground_truth_60.txt --n_height 64 --n_width 96 --n_batch 2 --min_pool_sizes_sparse_to_dense_pool 5 7 "
         "--max_pool_sizes_sparse_to_dense_pool 9 --seed 2 --checkpoint_path " +
         out.string();
}

// The `mondi train` flags of KITTI camera c (0 = left, 1 = right) from lists named
// <prefix>{images,sparse_depth,intrinsics,focal_length_baseline}_<side>.txt, teachers
// <prefix>teacher_output_<side>-<model>.txt, as the reference setup scripts name them.
inline std::string kitti_camera_flags(const std::string& prefix, int c, const std::vector<std::string>& teachers) {
  const std::string s = c == 0 ? "left" : "right", i = std::to_string(c);
  std::string f = " --train_image" + i + "_path " + prefix + "images_" + s + ".txt --train_sparse_depth" + i + "_path " +
                  prefix + "sparse_depth_" + s + ".txt --train_intrinsics" + i + "_path " + prefix + "intrinsics_" + s +
                  ".txt --train_focal_length_baseline" + i + "_path " + prefix + "focal_length_baseline_" + s +
                  ".txt --train_teacher_output" + i + "_paths";
  for (const auto& t : teachers) f += " " + prefix + "teacher_output_" + s + "-" + t + ".txt";
  return f;
}

// A 4-step monitored-distillation run on the VOID-style set (trained once, shared by the test cases).
inline const std::filesystem::path& void_run() {
  static const fs::path run_dir = [] {
    const fs::path r = work() / "run_void";
    ok("train " + void_train_flags(r) + " --max_steps 4 --n_checkpoint 2 --n_summary 4 --quiet");
    return r;
  }();
  return run_dir;
}


}  // namespace mondi::cli_test
