// What the program guarantees about its files and numbers, each case a defect that once gave a wrong
// result with exit 0 or lost data: kill -9 at any moment then --resume ends bit-identical with no
// temporaries left; bad samples, flags and imports are refused before work starts; outputs are
// atomic and never replace a non-regular file; a non-finite step never reaches the weights.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "cli_fixture.h"
#include "engine/file_writer.h"
#include "engine/image_file.h"
#include "engine/ops.h"
#include "engine/png.h"
#include "model/checkpoint.h"
#include "model/posenet.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"

using namespace mondi;
using namespace mondi::cli_test;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void spit(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << s;
}

int temps_in(const fs::path& dir) {
  int n = 0;
  for (auto& e : fs::recursive_directory_iterator(dir)) n += is_temp_name(e.path().filename().string());
  return n;
}

std::vector<long long> logged_steps(const fs::path& csv) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  std::vector<long long> steps;
  while (std::getline(f, line)) steps.push_back(std::stoll(line.substr(0, line.find(','))));
  return steps;
}

// A narrow student (0.1 M parameters) keeps each run near a second; the code paths are the same.
const char* kTinyNet =
    " --n_filters_encoder_image 8 8 16 16 16 --n_filters_encoder_depth 4 4 8 8 8 --n_filters_decoder 16 16 16 8 4";

// 6 steps, checkpoints (and validation) every 2: the run every kill test must reproduce.
std::string six_steps(const fs::path& out) {
  return "train " + void_train_flags(out) + kTinyNet + " --max_steps 6 --n_checkpoint 2 --n_summary 0 --quiet";
}

const std::string& reference_checkpoint() {
  static const std::string bytes = [] {
    const fs::path r = work() / "kill_reference";
    ok(six_steps(r));
    return slurp(r / "last.mondi");
  }();
  return bytes;
}

// Resumes (or restarts, when no checkpoint survived) until the run completes.
void finish(const fs::path& out) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    const bool have = fs::exists(out / "last.mondi");
    Result r = run(six_steps(out) + (have ? " --resume " + (out / "last.mondi").string() : ""));
    INFO(r.out);
    if (r.code == 0) return;
  }
  FAIL("the resumed run did not complete");
}

}  // namespace

TEST_CASE("resuming a finished run validates its last step once, without a duplicate log row") {
  const fs::path out = work() / "resume_finished";
  ok(six_steps(out));
  ok(six_steps(out) + " --resume " + (out / "last.mondi").string());
  CHECK(logged_steps(out / "validation.csv") == std::vector<long long>{2, 4, 6});
  CHECK(logged_steps(out / "train_log.csv") == std::vector<long long>{1, 2, 3, 4, 5, 6});
  std::ifstream log(out / "train_log.csv");
  std::string header;
  std::getline(log, header);
  CHECK(header.find(",skipped,at_min_depth,at_max_depth,capped_targets,mem_peak_live_mib,mem_pool_mib,mem_rss_mib,win_teacher0") !=
        std::string::npos);
}

namespace {

void check_same_end(const fs::path& out) {
  CHECK(slurp(out / "last.mondi") == reference_checkpoint());
  CHECK(temps_in(out) == 0);
  CHECK(logged_steps(out / "train_log.csv") == std::vector<long long>{1, 2, 3, 4, 5, 6});
  CHECK(logged_steps(out / "validation.csv") == std::vector<long long>{2, 4, 6});
}

}  // namespace

// The temporaries of a write that died are recognised by their free flock, not by their pid: pids are
// reused (pid_max is 32768 on many machines), so a dead writer's pid may belong to a live process.
TEST_CASE("remove_stale_temps: a dead writer's temporary goes even when its pid is reused; a live one stays") {
  const fs::path d = work() / "stale_temps";
  fs::create_directories(d);
  char host[256] = {};
  REQUIRE(::gethostname(host, sizeof host - 1) == 0);
  std::string h = host;  // as the writer names it
  for (char& c : h)
    if (c == '-' || c == '/') c = '_';
  auto temp = [&](const std::string& target, long pid) {
    const fs::path p = d / (target + ".mondi-tmp-" + h + "-" + std::to_string(pid) + "-0");
    spit(p, "partial");
    return p;
  };
  // A child that exits: its pid is dead.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  REQUIRE(child > 0);
  ::waitpid(child, nullptr, 0);
  const fs::path dead = temp("a.mondi", long(child));
  // pid 1 and this process are alive, but nothing holds these temporaries' locks: a reused pid.
  const fs::path reused = temp("b.mondi", 1);
  const fs::path own = temp("c.mondi", long(::getpid()));
  // A live writer: its temporary's lock is held.
  const fs::path live = temp("d.mondi", 1);
  const int fd = ::open(live.c_str(), O_RDONLY);
  REQUIRE(fd >= 0);
  REQUIRE(::flock(fd, LOCK_EX) == 0);
  CHECK(remove_stale_temps(d.string()) == 3);
  CHECK(!fs::exists(dead));
  CHECK(!fs::exists(reused));
  CHECK(!fs::exists(own));
  CHECK(fs::exists(live));
  ::close(fd);
  CHECK(remove_stale_temps(d.string()) == 1);
  CHECK(!fs::exists(live));
  // A completed write leaves no temporary behind.
  write_file_atomic((d / "e.txt").string(), "done");
  CHECK(temps_in(d) == 0);
}

TEST_CASE("kill -9 inside checkpoint writes, then --resume: bit-identical end state, no temporaries") {
  reference_checkpoint();
  // Durable writes of the run, in order: best, checkpoint-2, last (step 2), [best], checkpoint-4, last, ...
  // 1: nothing survives (restart); 3: last.mondi torn (restart); 5: a step-4 write (resume from 2).
  for (int k : {1, 3, 5}) {
    const fs::path out = work() / ("kill_in_write_" + std::to_string(k));
    Result r = sh("env MONDI_TEST_KILL_IN_WRITE=" + std::to_string(k) + " " + bin() + " " + six_steps(out));
    INFO("kill in durable write " << k << "\n" << r.out);
    CHECK(r.code == 128 + SIGKILL);
    CHECK(temps_in(out) >= 1);  // the half-written temporary a crash leaves
    finish(out);
    check_same_end(out);
  }
}

TEST_CASE("kill -9 at arbitrary moments, then --resume: bit-identical end state") {
  reference_checkpoint();
  for (const char* after : {"0.3", "0.6", "0.9"}) {
    const fs::path out = work() / (std::string("kill_at_") + after);
    Result r = sh("timeout -s KILL " + std::string(after) + " " + bin() + " " + six_steps(out));
    INFO("killed after " << after << " s: exit " << r.code << "\n" << r.out);
    finish(out);
    check_same_end(out);
  }
}

TEST_CASE("a non-finite gradient never reaches the weights") {
  const std::string four_steps = std::string(kTinyNet) + " --max_steps 4 --n_checkpoint 2 --n_summary 0 --quiet";
  const fs::path ref = work() / "poison_reference";
  ok("train " + void_train_flags(ref) + four_steps);
  // The same run with one weight gradient made NaN at step 3.
  auto poisoned = [&](const fs::path& out, const std::string& extra) {
    return sh("env MONDI_TEST_POISON_STEP=3 " + bin() + " train " + void_train_flags(out) + four_steps + extra);
  };
  SUBCASE("default: stop, save the last good step, say what was kept") {
    const fs::path out = work() / "poison_stop";
    Result r = poisoned(out, "");
    INFO(r.out);
    CHECK(r.code == 1);
    CHECK(r.out.find("non-finite depth-net gradient at step 3") != std::string::npos);
    CHECK(r.out.find("the state after step 2 (the last good step) is saved as") != std::string::npos);
    const model::Checkpoint kept = model::load_checkpoint((out / "last.mondi").string());
    const model::Checkpoint good = model::load_checkpoint((ref / "checkpoint-2.mondi").string());
    CHECK(kept.meta.at("step") == "2");
    REQUIRE(kept.tensors.size() == good.tensors.size());
    for (std::size_t i = 0; i < kept.tensors.size(); ++i)
      CHECK(kept.tensors[i].second.to_vector() == good.tensors[i].second.to_vector());
  }
  SUBCASE("--skip_nonfinite_steps: the step's update is skipped and logged") {
    const fs::path out = work() / "poison_skip";
    Result r = poisoned(out, " --skip_nonfinite_steps");
    INFO(r.out);
    CHECK(r.code == 0);
    CHECK(r.out.find("1 step(s) had a non-finite loss or gradient and were skipped") != std::string::npos);
    std::ifstream log(out / "train_log.csv");
    std::string header, line;
    std::getline(log, header);
    int skipped_col = 0;
    for (std::size_t p = 0, c = 0; p < header.size(); ++p) {
      if (header.compare(p, 8, "skipped,") == 0 || header.compare(p, 8, "skipped") == 0) {
        skipped_col = int(c);
        break;
      }
      c += header[p] == ',';
    }
    REQUIRE(skipped_col > 0);
    std::vector<std::string> flags;
    while (std::getline(log, line)) {
      std::size_t p = 0;
      for (int c = 0; c < skipped_col; ++c) p = line.find(',', p) + 1;
      flags.push_back(line.substr(p, line.find(',', p) - p));
    }
    CHECK(flags == std::vector<std::string>{"0", "0", "1", "0"});
  }
}

TEST_CASE("training data is checked before work starts") {
  const std::string tr = (void_set() / "training/void/void_train").string();
  const fs::path d = work() / "bad_samples";
  fs::create_directories(d);
  // Teacher 0's map of sample 3 is all zero.
  data::PathList t0 = data::read_path_list(tr + "_teacher_output_60-nearest.txt");
  Tensor z = read_depth_image(t0.paths[3]);
  std::fill(z.data<float>(), z.data<float>() + z.numel(), 0.0f);
  write_depth_png((d / "zero_teacher.png").string(), z);
  std::vector<std::string> paths = t0.paths;
  paths[3] = (d / "zero_teacher.png").string();
  data::write_path_list((d / "teacher0.txt").string(), paths);
  std::string flags = void_train_flags(d / "run") + kTinyNet;
  const std::string orig = tr + "_teacher_output_60-nearest.txt";
  flags.replace(flags.find(orig), orig.size(), (d / "teacher0.txt").string());

  Result r = run("train " + flags + " --max_steps 2 --quiet");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(r.out.find("teacher0.txt:4") != std::string::npos);
  CHECK(r.out.find("is all zero") != std::string::npos);
  CHECK(!fs::exists(d / "run" / "last.mondi"));

  r = run("train " + flags + " --max_steps 2 --quiet --skip_bad_samples");
  INFO(r.out);
  CHECK(r.code == 0);
  CHECK(r.out.find("dropped 1 of 6 training samples; 5 remain") != std::string::npos);

  // A sparse map with no point.
  data::PathList sz = data::read_path_list(tr + "_sparse_depth_60.txt");
  Tensor e = read_depth_image(sz.paths[0]);
  std::fill(e.data<float>(), e.data<float>() + e.numel(), 0.0f);
  write_depth_png((d / "empty_sparse.png").string(), e);
  paths = sz.paths;
  paths[0] = (d / "empty_sparse.png").string();
  data::write_path_list((d / "sparse.txt").string(), paths);
  flags = void_train_flags(d / "run2") + kTinyNet;
  const std::string so = tr + "_sparse_depth_60.txt";
  flags.replace(flags.find(so), so.size(), (d / "sparse.txt").string());
  r = run("train " + flags + " --max_steps 2 --quiet");
  CHECK(r.code == 1);
  CHECK(r.out.find("sparse.txt:1") != std::string::npos);
  CHECK(r.out.find("has no points") != std::string::npos);
}

TEST_CASE("numeric flags: ranges are checked, integers never wrap") {
  struct Case {
    const char* args;
    const char* expect;
  };
  const Case cases[] = {
      {"synth --output_path /tmp/x --height 4294967344", "--height: 4294967344 is outside the valid range"},
      {"train --checkpoint_path /tmp/x --n_batch 4294967298", "--n_batch: 4294967298 is outside the valid range"},
      {"train --checkpoint_path /tmp/x --n_thread 100000", "--n_thread: 100000 is outside the valid range [0, 1024]"},
      {"train --checkpoint_path /tmp/x --n_thread 5000", "--n_thread: 5000 is outside"},
      {"train --checkpoint_path /tmp/x --learning_rates_depth 0", "--learning_rates_depth: 0 is outside the valid range (0, 1]"},
      {"train --checkpoint_path /tmp/x --learning_rates_depth 1e-4 -1e-4", "--learning_rates_depth: -1e-4 is outside"},
      {"train --checkpoint_path /tmp/x --w_ensemble_depth nan", "--w_ensemble_depth: expected a finite number"},
      {"import-rgbd --depth_scale -1", "--depth_scale: -1 is outside"},
      {"import-rgbd --density nan", "--density: expected a finite number"},
      {"eval --error_map_max 0", "--error_map_max: 0 is outside"},
  };
  for (const auto& c : cases) {
    Result r = run(c.args);
    INFO(c.args << "\n" << r.out);
    CHECK(r.code == 2);
    CHECK(r.out.find(c.expect) != std::string::npos);
  }
}

TEST_CASE("lists: a blank line inside is an error naming it, in every command") {
  const std::string te = (void_set() / "testing/void/void_test").string();
  const fs::path d = work() / "gap_lists";
  fs::create_directories(d);
  const auto gt = data::read_path_list(te + "_ground_truth_60.txt").paths;
  spit(d / "gt.txt", gt[0] + "\n\n" + gt[1] + "\n");
  Result r = run("eval --ground_truth_path " + (d / "gt.txt").string() + " --prediction_path " + te +
                 "_teacher_output_60-nearest.txt");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(r.out.find("gt.txt:2: blank line inside the list") != std::string::npos);
}

TEST_CASE("outputs: atomic, never over a non-regular file, existing files kept when a run fails") {
  const std::string te = (void_set() / "testing/void/void_test").string();
  const fs::path d = work() / "outputs";
  fs::create_directories(d);
  SUBCASE("eval --output_csv keeps the old file when the run fails") {
    spit(d / "old.csv", "precious\n");
    spit(d / "gt_missing.txt", (d / "no_such_gt.png").string() + "\n" + (d / "no_such_gt2.png").string() + "\n");
    Result r = run("eval --ground_truth_path " + (d / "gt_missing.txt").string() + " --prediction_path " + te +
                   "_teacher_output_60-nearest.txt --output_csv " + (d / "old.csv").string());
    CHECK(r.code == 1);
    CHECK(slurp(d / "old.csv") == "precious\n");
  }
  SUBCASE("a fifo at an output path is an error and stays a fifo") {
    const fs::path fifo = d / "pipe.csv";
    REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
    Result r = run("eval --ground_truth_path " + te + "_ground_truth_60.txt --prediction_path " + te +
                   "_teacher_output_60-nearest.txt --output_csv " + fifo.string());
    INFO(r.out);
    CHECK(r.code == 1);
    CHECK(r.out.find("not a regular file") != std::string::npos);
    CHECK(fs::is_fifo(fifo));
    CHECK_THROWS(write_file_atomic(fifo.string(), "x"));
    CHECK(fs::is_fifo(fifo));
  }
  SUBCASE("infer: same file names in different folders get different outputs") {
    const auto img = data::read_path_list(te + "_image_60.txt").paths;
    const auto sz = data::read_path_list(te + "_sparse_depth_60.txt").paths;
    const auto K = data::read_path_list(te + "_intrinsics_60.txt").paths;
    for (const char* s : {"a", "b"}) {
      fs::create_directories(d / "in" / s);
      fs::copy_file(img[s[0] == 'a' ? 0 : 1], d / "in" / s / "frame.png", fs::copy_options::overwrite_existing);
    }
    ok("infer --synthetic_weights --image " + (d / "in/a/frame.png").string() + " " + (d / "in/b/frame.png").string() +
       " --sparse_depth " + sz[0] + " " + sz[1] + " --intrinsics " + K[0] + " --output_dir " + (d / "out").string());
    CHECK(fs::exists(d / "out/a/frame_depth.png"));
    CHECK(fs::exists(d / "out/b/frame_depth.png"));
    CHECK(slurp(d / "out/a/frame_depth.png") != slurp(d / "out/b/frame_depth.png"));
  }
  SUBCASE("a log written with other columns is refused, never appended to") {
    const fs::path log = d / "other_columns.csv";
    spit(log, "step,loss\n1,0.5\n");
    { LogFile same(log.string(), "step,loss"); same.append_line("2,0.25"); }
    CHECK(slurp(log) == "step,loss\n1,0.5\n2,0.25\n");
    std::string err;
    try {
      LogFile other(log.string(), "step,loss,mem_rss_mib");
    } catch (const std::exception& e) {
      err = e.what();
    }
    CHECK(err.find("other_columns.csv: its columns (step,loss) are not the ones this run logs") != std::string::npos);
    CHECK(slurp(log) == "step,loss\n1,0.5\n2,0.25\n");
  }
  SUBCASE("a full device: the write fails naming the file, the old file stays, no temporary is left") {
    spit(d / "target.bin", "old content");
    struct rlimit old {};
    REQUIRE(::getrlimit(RLIMIT_FSIZE, &old) == 0);
    auto* prev = ::signal(SIGXFSZ, SIG_IGN);
    struct rlimit small = old;
    small.rlim_cur = 1 << 16;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
    std::string err;
    try {
      write_file_atomic((d / "target.bin").string(), std::string(1 << 20, 'x'));
    } catch (const std::exception& e) {
      err = e.what();
    }
    std::string log_err;
    try {
      LogFile log((d / "log.csv").string(), "step");
      for (int i = 0; i < 100000; ++i) log.append_line("1234567890");
    } catch (const std::exception& e) {
      log_err = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &old);
    ::signal(SIGXFSZ, prev);
    CHECK(err.find("target.bin: write failed") != std::string::npos);
    CHECK(log_err.find("log.csv: write failed") != std::string::npos);
    CHECK(slurp(d / "target.bin") == "old content");
    CHECK(temps_in(d) == 0);
  }
}

TEST_CASE("a checkpoint with NaN weights is refused, also as a teacher") {
  const std::string te = (void_set() / "testing/void/void_test").string();
  model::Checkpoint c = model::load_checkpoint((void_run() / "last.mondi").string());
  std::string name;
  for (auto& [n, t] : c.tensors)
    if (n.rfind("depth.", 0) == 0 && t.dtype() == DType::F32) {
      t.data<float>()[0] = std::numeric_limits<float>::quiet_NaN();
      name = n;
      break;
    }
  const fs::path bad = work() / "nan_weights.mondi";
  model::save_checkpoint(bad.string(), c);
  Result r = run("teachers --checkpoint " + bad.string() + " --image_path " + te + "_image_60.txt --sparse_depth_path " +
                 te + "_sparse_depth_60.txt --intrinsics_path " + te + "_intrinsics_60.txt --output_path " +
                 (work() / "nan_teacher").string());
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(r.out.find("nan_weights.mondi") != std::string::npos);
  CHECK(r.out.find("non-finite") != std::string::npos);
  CHECK(r.out.find(name.substr(6)) != std::string::npos);
}

TEST_CASE("import-rgbd refuses unordered timestamps and a singular K") {
  const fs::path d = work() / "tum_bad";
  fs::create_directories(d / "rgb");
  fs::create_directories(d / "depth");
  Image8 rgb{8, 8, 3, std::vector<uint8_t>(8 * 8 * 3, 128)};
  Image16 dep{8, 8, std::vector<uint16_t>(64, 15000)};
  for (int i = 0; i < 3; ++i) {
    write_png8((d / "rgb" / (std::to_string(i) + ".png")).string(), rgb);
    write_png16((d / "depth" / (std::to_string(i) + ".png")).string(), dep);
  }
  spit(d / "depth.txt", "# depth\n1.00 depth/0.png\n2.00 depth/1.png\n3.00 depth/2.png\n");
  spit(d / "camera-intrinsics.txt", "5 0 4\n0 5 4\n0 0 1\n");
  const std::string cmd = "import-rgbd --input " + d.string() + " --output " + (work() / "tum_out").string() + " --n_points 4";
  spit(d / "rgb.txt", "1.00 rgb/0.png\n1.00 rgb/1.png\n3.00 rgb/2.png\n");
  Result r = run(cmd);
  INFO(r.out);
  CHECK(r.code != 0);
  CHECK(r.out.find("rgb.txt:2: timestamp 1.00 repeats") != std::string::npos);
  spit(d / "rgb.txt", "1.00 rgb/0.png\n3.00 rgb/1.png\n2.00 rgb/2.png\n");
  r = run(cmd);
  CHECK(r.code != 0);
  CHECK(r.out.find("rgb.txt:3: timestamp 2.00 goes backwards") != std::string::npos);
  spit(d / "rgb.txt", "1.00 rgb/0.png\n2.00 rgb/1.png\n3.00 rgb/2.png\n");
  spit(d / "camera-intrinsics.txt", "5 0 4\n0 5 4\n0 0 0\n");
  r = run(cmd);
  CHECK(r.code != 0);
  CHECK(r.out.find("camera-intrinsics.txt") != std::string::npos);
  CHECK(r.out.find("[[fx, s, cx], [0, fy, cy], [0, 0, 1]]") != std::string::npos);
  spit(d / "camera-intrinsics.txt", "5 0 4\n0 5 4\n0 0 1\n");
  r = run(cmd);
  INFO(r.out);
  CHECK(r.code == 0);
  CHECK(r.out.find("median depth 3.000 m") != std::string::npos);
  r = run(cmd + " --depth_scale 1000");  // 15000 raw = 15 m: implausible median, warned
  CHECK(r.code == 0);
  CHECK(r.out.find("implausible for an RGB-D camera") != std::string::npos);
  r = run(cmd + " --max_point_depth 2");  // every pixel is 3 m: no point may be sampled
  CHECK(r.code == 0);
  CHECK(r.out.find("3 frame(s) got no sparse point") != std::string::npos);
}

TEST_CASE("batch norm with one value per channel names the layer") {
  model::PoseNet net;
  Tensor a = Tensor::zeros({1, 32, 32, 3});
  std::string err;
  try {
    net.forward(constant(a), constant(a));
  } catch (const std::exception& e) {
    err = e.what();
  }
  CHECK(err.find("PoseNet encoder.") != std::string::npos);
  CHECK(err.find("expected more than 1 value per channel") != std::string::npos);
}
