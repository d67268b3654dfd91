// The training loop end to end on a tiny synthetic dataset (64×96): the loss decreases, a resumed
// run is bit-identical to a straight one, and 1 and 2 threads give the same bits.
#include <doctest/doctest.h>

#include <omp.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <vector>

#include "data_fixture.h"
#include "engine/image_file.h"
#include "engine/png.h"
#include "model/checkpoint.h"
#include "train/data/path_list.h"
#include "train/pose_error.h"
#include "train/synth/write_dataset.h"
#include "train/trainer.h"

using namespace mondi;
namespace fs = std::filesystem;

namespace {

const data::testing::ScratchFolder& scratch() {
  static const data::testing::ScratchFolder dir("test_train");
  return dir;
}

const fs::path& dataset_root() {
  static const fs::path root = [] {
    fs::path r = scratch().path / "data";
    synth::SynthOptions o;
    o.output_path = r.string();
    o.seed = 3;
    o.n_train = 8;
    o.n_val = 2;
    o.n_test = 0;
    o.height = 64;
    o.width = 96;
    o.n_points = {60};
    o.samples_per_sequence = 4;
    o.progress = false;
    synth::write_synth_dataset(o);
    // Two teachers from the ground truth: one 10% too far, one exact but with a wrong block.
    const auto gt = data::read_path_list((r / "training/void/void_train_ground_truth_60.txt").string());
    for (int t = 0; t < 2; ++t) {
      std::vector<std::string> out;
      for (size_t i = 0; i < gt.paths.size(); ++i) {
        Tensor d = read_depth_image(gt.paths[i]);
        float* p = d.data<float>();
        for (int64_t k = 0; k < d.numel(); ++k) {
          const int64_t y = k / 96, x = k % 96;
          if (t == 0) p[k] *= 1.1f;
          else if (y > 20 && y < 40 && x > 30 && x < 60) p[k] *= 0.6f;
        }
        const fs::path f = r / ("teacher" + std::to_string(t)) / (std::to_string(i) + ".png");
        fs::create_directories(f.parent_path());
        write_depth_png(f.string(), d);
        out.push_back(f.string());
      }
      data::write_path_list((r / ("teacher" + std::to_string(t) + ".txt")).string(), out);
    }
    return r;
  }();
  return root;
}

train::TrainConfig tiny_config(const std::string& out, bool posenet) {
  const fs::path r = dataset_root();
  auto list = [&](const char* what) { return (r / ("training/void/void_train_" + std::string(what) + "_60.txt")).string(); };
  train::TrainConfig c;
  c.train_data.stream0.image = list("image");
  c.train_data.stream0.sparse_depth = list("sparse_depth");
  c.train_data.stream0.ground_truth = list("ground_truth");
  c.train_data.stream0.intrinsics = list("intrinsics");
  c.train_data.stream0.pose = list("pose");
  c.train_data.stream0.teachers = {(r / "teacher0.txt").string(), (r / "teacher1.txt").string()};
  c.augment = data::AugmentConfig::void_reference();
  c.augment.crop_height = 64;
  c.augment.crop_width = 96;
  c.depth_net = model::DepthNetConfig::student();
  c.depth_net.min_pool_sizes = {5, 7};
  c.depth_net.max_pool_sizes = {9};
  c.use_given_pose = !posenet;
  c.n_batch = 2;
  c.lr_depth = train::PiecewiseSchedule({2e-4}, {100}, "lr");
  c.lr_pose = c.lr_depth;
  c.checkpoint_path = (scratch().path / "runs" / out).string();
  fs::remove_all(c.checkpoint_path);
  c.n_checkpoint = 1000;
  c.n_summary = 0;
  c.quiet = true;
  c.seed = 5;
  return c;
}

std::vector<float> params_of(train::Trainer& t) {
  const Tensor& v = t.depth_net().params().values();
  return std::vector<float>(v.data<float>(), v.data<float>() + v.numel());
}

std::vector<double> column(const std::string& csv, int col) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  std::vector<double> v;
  while (std::getline(f, line)) {
    size_t pos = 0;
    for (int c = 0; c < col; ++c) pos = line.find(',', pos) + 1;
    v.push_back(std::stod(line.substr(pos)));
  }
  return v;
}

}  // namespace

TEST_CASE("a tiny monitored-distillation run lowers its loss and writes logs and checkpoints") {
  train::TrainConfig c = tiny_config("decrease", false);
  c.max_steps = 40;
  train::Trainer t(c);
  t.run();
  const auto loss = column(c.checkpoint_path + "/train_log.csv", 2);
  REQUIRE(loss.size() == 40);
  double first = 0, last = 0;
  for (int i = 0; i < 8; ++i) {
    first += loss[i] / 8;
    last += loss[32 + i] / 8;
  }
  MESSAGE("mean loss of steps 1-8: " << first << ", of steps 33-40: " << last);
  CHECK(last < 0.8 * first);
  CHECK(fs::exists(c.checkpoint_path + "/last.mondi"));
  CHECK(model::load_checkpoint(c.checkpoint_path + "/last.mondi").meta.at("step") == "40");
}

TEST_CASE("pose_error: translation error and lengths, and the rotation angle of R̂ᵀR") {
  // T: 10° about z, t = (0.3, 0, 0.4); T̂: 25° about z, t̂ = (0.3, 0.12, 0.4) — 15° and 0.12 m apart.
  auto pose = [](double deg, double tx, double ty, double tz) {
    const double a = deg * std::acos(-1.0) / 180.0;
    Tensor T = Tensor::zeros({1, 4, 4}, DType::F64);
    double* p = T.data<double>();
    p[0] = std::cos(a), p[1] = -std::sin(a), p[4] = std::sin(a), p[5] = std::cos(a), p[10] = 1, p[15] = 1;
    p[3] = tx, p[7] = ty, p[11] = tz;
    return T;
  };
  const train::PoseError e = train::pose_error(pose(25, 0.3, 0.12, 0.4).to(DType::F32), pose(10, 0.3, 0, 0.4));
  CHECK(e.t_err == doctest::Approx(0.12).epsilon(1e-6));
  CHECK(e.t_norm == doctest::Approx(0.5).epsilon(1e-6));
  CHECK(e.t_norm_hat == doctest::Approx(std::sqrt(0.25 + 0.0144)).epsilon(1e-6));
  CHECK(e.r_err_deg == doctest::Approx(15.0).epsilon(1e-4));
  const train::PoseError same = train::pose_error(pose(10, 0.3, 0, 0.4), pose(10, 0.3, 0, 0.4));
  CHECK(same.t_err == 0.0);
  CHECK(same.r_err_deg == doctest::Approx(0.0).epsilon(1e-6));
  CHECK_THROWS_AS(train::pose_error(Tensor::zeros({3, 3}), pose(0, 0, 0, 0)), std::invalid_argument);
}

TEST_CASE("with PoseNet and true poses in the lists, train_log.csv measures PoseNet against them") {
  for (bool posenet : {true, false}) {
    train::TrainConfig c = tiny_config(posenet ? "pose_error_posenet" : "pose_error_given", posenet);
    c.max_steps = 2;
    train::Trainer(c).run();
    std::ifstream log(c.checkpoint_path + "/train_log.csv");
    std::string header, row;
    REQUIRE(std::getline(log, header));
    CHECK(header.ends_with(",pose_t_err_m,pose_t_ratio,pose_r_err_deg") == posenet);
    if (!posenet) continue;
    while (std::getline(log, row)) {
      const std::size_t c3 = row.rfind(','), c2 = row.rfind(',', c3 - 1), c1 = row.rfind(',', c2 - 1);
      const double t_err = std::stod(row.substr(c1 + 1, c2 - c1 - 1)), ratio = std::stod(row.substr(c2 + 1, c3 - c2 - 1));
      const double r_err = std::stod(row.substr(c3 + 1));
      CHECK(std::isfinite(t_err));
      CHECK(t_err > 0);  // a fresh PoseNet does not hit the true pose
      CHECK(std::isfinite(ratio));
      CHECK(ratio > 0);
      CHECK(r_err >= 0);
      CHECK(r_err <= 180);
    }
  }
}

TEST_CASE("resume continues bit-exactly: 2N straight steps equal N + resume + N") {
  const int n = 3;
  train::TrainConfig a = tiny_config("straight", true);
  a.max_steps = 2 * n;
  train::Trainer ta(a);
  ta.run();
  train::TrainConfig b = tiny_config("resumed", true);
  b.max_steps = n;
  { train::Trainer tb(b); tb.run(); }
  train::TrainConfig b2 = b;
  b2.max_steps = 2 * n;
  b2.resume_path = b.checkpoint_path + "/last.mondi";
  train::Trainer tb2(b2);
  CHECK(tb2.step() == n);
  tb2.run();
  const auto pa = params_of(ta), pb = params_of(tb2);
  REQUIRE(pa.size() == pb.size());
  CHECK(std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(float)) == 0);
  const Tensor& qa = ta.pose_net()->params().values();
  const Tensor& qb = tb2.pose_net()->params().values();
  CHECK(std::memcmp(qa.raw(), qb.raw(), qa.bytes()) == 0);
}

TEST_CASE("1 and 2 threads give bit-identical training") {
  const int saved = omp_get_max_threads();
  std::vector<float> p[2];
  for (int k = 0; k < 2; ++k) {
    omp_set_num_threads(k + 1);
    train::TrainConfig c = tiny_config("threads" + std::to_string(k), true);
    c.max_steps = 3;
    train::Trainer t(c);
    t.run();
    p[k] = params_of(t);
  }
  omp_set_num_threads(saved);
  CHECK(std::memcmp(p[0].data(), p[1].data(), p[0].size() * sizeof(float)) == 0);
}

TEST_CASE("--profile writes each step's time by op, adding up to its step time, and changes no result") {
  std::vector<float> p[2];
  std::string profile_csv;
  for (int k = 0; k < 2; ++k) {
    train::TrainConfig c = tiny_config("profile" + std::to_string(k), true);
    c.max_steps = 3;
    c.profile = k == 1;
    train::Trainer t(c);
    t.run();
    p[k] = params_of(t);
    CHECK(fs::exists(c.checkpoint_path + "/op_profile.csv") == c.profile);
    if (c.profile) profile_csv = c.checkpoint_path + "/op_profile.csv";
  }
  CHECK(std::memcmp(p[0].data(), p[1].data(), p[0].size() * sizeof(float)) == 0);
  std::ifstream f(profile_csv);
  std::string line;
  std::getline(f, line);
  CHECK(line == "step,op,phase,calls,seconds,gflop,shape");
  std::map<int, double> sum;
  std::map<std::string, double> gflop;
  double untimed_min = 1;
  while (std::getline(f, line)) {
    std::vector<std::string> col;
    for (size_t a = 0, b; a <= line.size(); a = b + 1) {
      b = std::min(line.find(',', a), line.size());
      col.push_back(line.substr(a, b - a));
    }
    REQUIRE(col.size() == 7);
    sum[std::stoi(col[0])] += std::stod(col[4]);
    gflop[col[1]] += std::stod(col[5]);
    if (col[1] == "untimed") untimed_min = std::min(untimed_min, std::stod(col[4]));
  }
  const auto step_seconds = column(fs::path(profile_csv).parent_path().string() + "/train_log.csv", 12);
  REQUIRE(sum.size() == 3);
  REQUIRE(step_seconds.size() == 3);
  // Each row is printed to 1 µs and step_seconds to 0.1 ms.
  for (int s = 1; s <= 3; ++s) CHECK(std::abs(sum[s] - step_seconds[size_t(s - 1)]) < 1e-3);
  CHECK(untimed_min > -1e-4);
  for (const char* op : {"conv3x3.forward", "conv3x3.backward_data", "conv3x3.backward_weights", "conv1x1.forward"})
    CHECK_MESSAGE(gflop[op] > 0, op);
  for (const char* op : {"teacher_selection", "adam", "grid_sample", "ssim_residual", "batch_norm_train"})
    CHECK_MESSAGE(gflop.count(op) == 1, op);
}

TEST_CASE("bad configurations fail with messages naming the flag") {
  train::TrainConfig c = tiny_config("bad", false);
  c.train_data.stream0.teachers.clear();
  CHECK_THROWS_WITH_AS(train::Trainer{c}, doctest::Contains("--train_teacher_output0_paths"), std::invalid_argument);
  c = tiny_config("bad", false);
  c.train_data.stream0.pose.clear();
  CHECK_THROWS_WITH_AS(train::Trainer{c}, doctest::Contains("--train_pose0_path"), std::invalid_argument);
  c = tiny_config("bad", false);
  c.stereo = true;
  CHECK_THROWS_WITH_AS(train::Trainer{c}, doctest::Contains("stereo"), std::invalid_argument);
}
