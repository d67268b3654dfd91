// `mpirun -np N mondi …` against one process: training gives byte-identical checkpoints, a checkpoint
// resumes bit-exactly on another number of ranks, a failing rank ends the run with its name and no
// checkpoint, and teachers / eval write the files one process writes. Skipped without MPI.
#include <chrono>
#include <fstream>
#include <iterator>

#include "cli_fixture.h"
#include "engine/image_file.h"
#include "engine/png.h"
#include "train/data/path_list.h"

using namespace mondi::cli_test;

namespace {

bool have_mpi() { return std::string(MONDI_MPIEXEC).size() > 0; }

// `mondi <args>` on n processes of one thread each (root is allowed: CI runs as root).
Result mpi(int n, const std::string& args) {
  return sh(std::string("'") + MONDI_MPIEXEC + "' --allow-run-as-root --oversubscribe -np " + std::to_string(n) +
            " -x OMP_NUM_THREADS=1 -x ASAN_OPTIONS=detect_leaks=0 " + bin() + " " + args);
}
std::string mpi_ok(int n, const std::string& args) {
  Result r = mpi(n, args);
  INFO("mpirun -np " << n << " mondi " << args << "\n" << r.out);
  REQUIRE(r.code == 0);
  return r.out;
}

std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  REQUIRE_MESSAGE(in.good(), p.string());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Every regular file below `a` exists below `b` with the same bytes, and no more.
void check_same_tree(const fs::path& a, const fs::path& b) {
  int n = 0;
  for (auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    INFO(rel.string());
    CHECK(bytes(e.path()) == bytes(b / rel));
    ++n;
  }
  int m = 0;
  for (auto& e : fs::recursive_directory_iterator(b)) m += e.is_regular_file();
  CHECK(n == m);
  CHECK(n > 0);
}

// The tiny VOID-style set trained with the pose network (its batch norm spans the ranks).
std::string posenet_flags(const fs::path& out) {
  std::string f = void_train_flags(out);
  const std::string given = " --use_given_pose";
  f.erase(f.find(given), given.size());
  return f + " --epoch_pose_for_ensemble 1 --n_checkpoint 2 --quiet";
}

}  // namespace

TEST_CASE("mpirun train: 2 ranks write the checkpoint 1 rank writes; it resumes on 1 rank bit-exactly") {
  if (!have_mpi()) {
    MESSAGE("built without MPI: skipped");
    return;
  }
  const fs::path one = work() / "mpi_train_1", two = work() / "mpi_train_2", resumed = work() / "mpi_train_2to1";
  ok("train " + posenet_flags(one) + " --max_steps 4");
  mpi_ok(2, "train " + posenet_flags(two) + " --max_steps 4");
  for (const char* f : {"last.mondi", "checkpoint-2.mondi", "best.mondi", "selection_stats.csv", "validation.csv"}) {
    INFO(f);
    CHECK(bytes(one / f) == bytes(two / f));
  }
  // A checkpoint holds no per-rank state: 2 ranks to step 2, then 1 rank on to step 4.
  mpi_ok(2, "train " + posenet_flags(resumed) + " --max_steps 2");
  ok("train " + posenet_flags(resumed) + " --max_steps 4 --resume " + (resumed / "last.mondi").string());
  CHECK(bytes(one / "last.mondi") == bytes(resumed / "last.mondi"));
}

TEST_CASE("mpirun train: KITTI stereo + monocular with the left/right swap gives the 1-rank checkpoint") {
  if (!have_mpi()) return;
  const fs::path d = work() / "mpi_kitti";
  ok("synth --mode kitti --output_path " + d.string() +
     " --seed 6 --n_train 4 --n_val 0 --n_test 0 --height 64 --width 208 --samples_per_sequence 4 --quiet");
  const std::string k = (d / "training/kitti/kitti_train_").string();
  for (const std::string s : {"left", "right"})
    ok("teachers --method nearest ip_basic --image_path " + k + "images_" + s + ".txt --sparse_depth_path " + k +
       "sparse_depth_" + s + ".txt --output_path " + (d / ("teachers_" + s)).string() + " --output_list_prefix " + k +
       "teacher_output_" + s);
  std::string cams;
  for (int c = 0; c < 2; ++c) {
    const std::string s = c == 0 ? "left" : "right", i = std::to_string(c);
    cams += " --train_image" + i + "_path " + k + "images_" + s + ".txt --train_sparse_depth" + i + "_path " + k +
            "sparse_depth_" + s + ".txt --train_intrinsics" + i + "_path " + k + "intrinsics_" + s +
            ".txt --train_focal_length_baseline" + i + "_path " + k + "focal_length_baseline_" + s +
            ".txt --train_teacher_output" + i + "_paths " + k + "teacher_output_" + s + "-nearest.txt " + k +
            "teacher_output_" + s + "-ip_basic.txt";
  }
  auto flags = [&](const fs::path& out) {
    return "train --dataset kitti --supervision_types monocular stereo --augmentation_random_swap" + cams +
           " --n_height 64 --n_width 208 --n_batch 4 --min_pool_sizes_sparse_to_dense_pool 5 7"
           " --max_pool_sizes_sparse_to_dense_pool 9 --epoch_pose_for_ensemble 1 --max_steps 3 --n_checkpoint 0"
           " --quiet --checkpoint_path " + out.string();
  };
  ok(flags(d / "one"));
  mpi_ok(2, flags(d / "two"));
  CHECK(bytes(d / "one" / "last.mondi") == bytes(d / "two" / "last.mondi"));
}

TEST_CASE("mpirun train: the start-up scan is split over the ranks and every rank drops the same samples") {
  if (!have_mpi()) return;
  // Teacher 0's map of sample 3 (found by rank 1 of 2) is all zero.
  const std::string tr = (void_set() / "training/void/void_train").string();
  const fs::path d = work() / "mpi_scan";
  fs::create_directories(d);
  mondi::data::PathList t0 = mondi::data::read_path_list(tr + "_teacher_output_60-nearest.txt");
  mondi::Tensor z = mondi::read_depth_image(t0.paths[3]);
  std::fill(z.data<float>(), z.data<float>() + z.numel(), 0.0f);
  mondi::write_depth_png((d / "zero_teacher.png").string(), z);
  std::vector<std::string> paths = t0.paths;
  paths[3] = (d / "zero_teacher.png").string();
  mondi::data::write_path_list((d / "teacher0.txt").string(), paths);
  auto flags = [&](const fs::path& out) {
    std::string f = posenet_flags(out);
    const std::string orig = tr + "_teacher_output_60-nearest.txt";
    f.replace(f.find(orig), orig.size(), (d / "teacher0.txt").string());
    // 5 samples remain: one batch of 5, split 2 + 3 (the ranks need not divide the batch).
    f.replace(f.find("--n_batch 2"), 11, "--n_batch 5");
    return f + " --max_steps 2";
  };
  Result r = mpi(2, "train " + flags(d / "refused"));
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(r.out.find("teacher0.txt:4") != std::string::npos);
  CHECK(r.out.find("teacher0.txt:4") == r.out.rfind("teacher0.txt:4"));  // said once, by rank 0
  CHECK(!fs::exists(d / "refused" / "last.mondi"));
  ok("train " + flags(d / "one") + " --skip_bad_samples");
  mpi_ok(2, "train " + flags(d / "two") + " --skip_bad_samples");
  CHECK(bytes(d / "one" / "last.mondi") == bytes(d / "two" / "last.mondi"));
}

TEST_CASE("mpirun train: a rank that fails ends every rank, names itself and leaves no checkpoint") {
  if (!have_mpi()) return;
  // Two samples, batch 2: each rank loads one per step. Both images are damaged, so whichever rank
  // reads first fails (images are not part of the start-up scan).
  const fs::path data = work() / "mpi_bad";
  fs::remove_all(data);
  fs::copy(void_set(), data, fs::copy_options::recursive);
  const std::string from = void_set().string(), to = data.string();
  auto moved = [&](std::string t) {
    for (std::size_t at = 0; (at = t.find(from, at)) != std::string::npos; at += to.size()) t.replace(at, from.size(), to);
    return t;
  };
  // The lists are relative to the dataset root, so the copy's lists name the copy's files.
  for (const std::string& p : mondi::data::read_path_list((data / "training/void/void_train_image_60.txt").string()).paths) {
    REQUIRE(p.rfind(to, 0) == 0);
    std::ofstream(p) << "not a png";
  }
  const std::string copy_flags = moved(posenet_flags(work() / "mpi_bad_run"));
  const auto t0 = std::chrono::steady_clock::now();
  Result r = mpi(2, "train " + copy_flags + " --max_steps 4");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(r.out);
  CHECK(r.code != 0);
  CHECK(seconds < 60);
  const bool named = r.out.find("rank 0 of 2") != std::string::npos || r.out.find("rank 1 of 2") != std::string::npos;
  CHECK(named);
  CHECK(r.out.find("void_train") != std::string::npos);  // the damaged file
  int checkpoints = 0;
  if (fs::exists(work() / "mpi_bad_run"))
    for (auto& e : fs::directory_iterator(work() / "mpi_bad_run")) checkpoints += e.path().extension() == ".mondi";
  CHECK(checkpoints == 0);
}

TEST_CASE("mpirun train: rank 0 killed while it writes a checkpoint ends the run; what is on disk is whole") {
  if (!have_mpi()) return;
  const fs::path whole = work() / "mpi_train_2";  // the complete 2-rank run of the first test case
  if (!fs::exists(whole / "last.mondi")) mpi_ok(2, "train " + posenet_flags(whole) + " --max_steps 4");
  const fs::path out = work() / "mpi_killed";
  Result r = sh(std::string("'") + MONDI_MPIEXEC + "' --allow-run-as-root --oversubscribe -np 2 -x OMP_NUM_THREADS=1 " +
                "-x ASAN_OPTIONS=detect_leaks=0 -x MONDI_TEST_KILL_IN_WRITE=2 " + bin() + " train " +
                posenet_flags(out) + " --max_steps 4");
  INFO(r.out);
  CHECK(r.code != 0);
  int whole_files = 0;
  for (auto& e : fs::directory_iterator(out)) {
    if (e.path().extension() != ".mondi") continue;
    CHECK(bytes(e.path()) == bytes(whole / e.path().filename()));
    ++whole_files;
  }
  CHECK(whole_files >= 1);  // the first write finished before the kill
}

TEST_CASE("mpirun teachers and eval write the files one process writes") {
  if (!have_mpi()) return;
  const std::string s = (void_set() / "training/void/void_train").string();
  auto teachers = [&](const fs::path& out) {
    return "teachers --method nearest geodesic ip_basic --image_path " + s + "_image_60.txt --sparse_depth_path " + s +
           "_sparse_depth_60.txt --intrinsics_path " + s + "_intrinsics_60.txt --output_path " + out.string() +
           " --output_list_prefix " + (out / "list").string();
  };
  const fs::path t1 = work() / "mpi_teachers_1", t2 = work() / "mpi_teachers_2";
  ok(teachers(t1));
  mpi_ok(2, teachers(t2));
  // The lists name their own folder: compare them with the folder names swapped.
  for (const char* m : {"nearest", "geodesic", "ip_basic"}) {
    std::string l2 = bytes(t2 / ("list-" + std::string(m) + ".txt"));
    for (std::size_t at = 0; (at = l2.find(t2.string(), at)) != std::string::npos; at += t1.string().size())
      l2.replace(at, t2.string().size(), t1.string());
    CHECK(bytes(t1 / ("list-" + std::string(m) + ".txt")) == l2);
    fs::remove(t1 / ("list-" + std::string(m) + ".txt"));
    fs::remove(t2 / ("list-" + std::string(m) + ".txt"));
  }
  check_same_tree(t1, t2);

  const std::string te = (void_set() / "testing/void/void_test").string();
  auto eval = [&](const fs::path& out) {
    return "eval --checkpoint " + (void_run() / "last.mondi").string() + " --image_path " + te +
           "_image_60.txt --sparse_depth_path " + te + "_sparse_depth_60.txt --intrinsics_path " + te +
           "_intrinsics_60.txt --ground_truth_path " + te + "_ground_truth_60.txt --output_csv " +
           (out / "metrics.csv").string() + " --error_map_path " + (out / "errors").string();
  };
  const fs::path e1 = work() / "mpi_eval_1", e2 = work() / "mpi_eval_2";
  const std::string out1 = ok(eval(e1));
  std::string out2 = mpi_ok(2, eval(e2));
  for (std::size_t at = 0; (at = out2.find(e2.string(), at)) != std::string::npos; at += e1.string().size())
    out2.replace(at, e2.string().size(), e1.string());
  CHECK(out1 == out2);  // rank 0 alone prints
  check_same_tree(e1, e2);
}

TEST_CASE("mpirun: commands that do not split their work refuse several processes") {
  if (!have_mpi()) return;
  Result r = mpi(2, "synth --output_path " + (work() / "mpi_synth").string() + " --n_train 2 --quiet");
  CHECK(r.code == 2);
  CHECK(r.out.find("runs as one process") != std::string::npos);
  CHECK(!fs::exists(work() / "mpi_synth"));
}
