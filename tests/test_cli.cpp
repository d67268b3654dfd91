// The `mondi` command line end to end, as a user runs it: synth → teachers → train → eval → infer on a
// tiny VOID-style set, stereo + monocular training on a tiny KITTI-style set, and bad input that must
// end with a message naming the flag or file and a non-zero exit (never a crash or a hang).
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_fixture.h"
#include "engine/image_file.h"
#include "engine/npy.h"
#include "engine/png.h"
#include "model/checkpoint.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"

using namespace mondi;
namespace fs = std::filesystem;

using namespace mondi::cli_test;

TEST_CASE("VOID-style pipeline: train with monitored distillation, evaluate with error maps, infer") {
  const fs::path& run_dir = void_run();
  CHECK(count_lines(run_dir / "train_log.csv") == 5);  // header + 4 steps
  CHECK(fs::exists(run_dir / "last.mondi"));
  CHECK(model::load_checkpoint((run_dir / "last.mondi").string()).meta.at("step") == "4");
  // One labelled montage per summary step (train/summary_montage.h), no folder of thumbnails.
  const fs::path summary = run_dir / "summaries" / "step4.png";
  REQUIRE(fs::is_regular_file(summary));
  CHECK(!fs::exists(run_dir / "summaries" / "step4"));
  const Image8 montage = read_png8(summary.string());
  CHECK(montage.W >= 4 * 192);  // four panel columns of the 64x96 images shown at 2x
  CHECK(montage.H >= 2 * 128);  // eight panels (no ground truth in this run): two rows

  const std::string te = (void_set() / "testing/void/void_test").string();
  const fs::path err = work() / "errors", csv = work() / "eval.csv";
  const std::string out = ok("eval --checkpoint " + (run_dir / "last.mondi").string() + " --image_path " + te +
                             "_image_60.txt --sparse_depth_path " + te + "_sparse_depth_60.txt --intrinsics_path " +
                             te + "_intrinsics_60.txt --ground_truth_path " + te + "_ground_truth_60.txt" +
                             " --teacher_paths " + te + "_teacher_output_60-nearest.txt --error_map_path " +
                             err.string() + " --output_csv " + csv.string() + " --montage " +
                             (work() / "montage.png").string() + " --montage_frames 3");
  CHECK(out.find("MAE") != std::string::npos);
  // The montage (train/eval/eval_montage.h): both test frames (3 asked for), one row each of 8 panels of
  // the 64x96 frames: image, sparse, nearest, model, gt, error, closest teacher, beats all.
  CHECK(out.find("montage of 2 frames") != std::string::npos);
  CHECK(out.find("montage of 2 frames") > out.find("(std over images)"));  // the metrics table stays whole
  const Image8 frames = read_png8((work() / "montage.png").string());
  CHECK(frames.W >= 8 * 96);
  CHECK(frames.H >= 2 * 64);
  {
    const Result r = run("eval --prediction_path " + te + "_teacher_output_60-nearest.txt --ground_truth_path " + te +
                         "_ground_truth_60.txt --montage " + (work() / "m2.png").string());
    CHECK(r.code == 2);
    CHECK(r.out.find("--montage needs --checkpoint") != std::string::npos);
    CHECK(!fs::exists(work() / "m2.png"));
  }
  CHECK(out.find("congruence of") != std::string::npos);
  CHECK(count_lines(csv) == 3);  // header + 2 test images
  // Error maps: <error_map_path>/<run folder>-<checkpoint stem>/<frame>.png, the frame named after its
  // ground truth file; a second run's last.mondi gets its own folder.
  const std::vector<std::string> gt = data::read_path_list(te + "_ground_truth_60.txt").paths;
  REQUIRE(gt.size() == 2);
  CHECK(out.find("error maps of " + (run_dir / "last.mondi").string() + " -> " + (err / "run_void-last").string()) !=
        std::string::npos);
  CHECK(out.find("error maps of ") > out.find("(std over images)"));  // after the metrics table
  fs::create_directories(work() / "other_run");
  fs::copy_file(run_dir / "last.mondi", work() / "other_run" / "last.mondi", fs::copy_options::overwrite_existing);
  ok("eval --checkpoint " + (work() / "other_run" / "last.mondi").string() + " --image_path " + te +
     "_image_60.txt --sparse_depth_path " + te + "_sparse_depth_60.txt --intrinsics_path " + te +
     "_intrinsics_60.txt --ground_truth_path " + te + "_ground_truth_60.txt --error_map_path " + err.string());
  for (const char* run : {"run_void-last", "other_run-last"})
    for (const auto& g : gt) {
      const fs::path png = err / run / (fs::path(g).stem().string() + ".png");
      INFO(png);
      REQUIRE(fs::exists(png));
      const Image8 im = read_png8(png.string());
      CHECK(im.H == 64);
      CHECK(im.W == 96);
    }

  const fs::path inf = work() / "infer";
  ok("infer --checkpoint " + (run_dir / "last.mondi").string() + " --image_list " + te +
     "_image_60.txt --sparse_depth_list " + te + "_sparse_depth_60.txt --intrinsics_list " + te +
     "_intrinsics_60.txt --output_dir " + inf.string() + " --save_npy");
  int n_png = 0;
  for (auto& e : fs::directory_iterator(inf)) n_png += e.path().extension() == ".png";
  CHECK(n_png >= 2);

  // The input fit: eval's per-image input_mae_mm is the MAE of the inferred depth at the frame's own
  // sparse points inside the VOID range, recomputed here from infer's float maps.
  CHECK(out.find("(against its input points)") > out.find("(std over images)"));
  std::ifstream csv_in(csv);
  std::string header, row, field;
  std::getline(csv_in, header);
  std::vector<std::string> cols;
  for (std::stringstream hs(header); std::getline(hs, field, ',');) cols.push_back(field);
  const auto col = std::find(cols.begin(), cols.end(), "input_mae_mm") - cols.begin();
  REQUIRE(col < std::ptrdiff_t(cols.size()));
  const std::vector<std::string> images = data::read_path_list(te + "_image_60.txt").paths;
  const std::vector<std::string> sparse = data::read_path_list(te + "_sparse_depth_60.txt").paths;
  REQUIRE(images.size() == 2);
  for (std::size_t i = 0; i < images.size(); ++i) {
    REQUIRE(std::getline(csv_in, row));
    std::vector<std::string> f;
    for (std::stringstream rs(row); std::getline(rs, field, ',');) f.push_back(field);
    REQUIRE(f.size() == cols.size());
    const Tensor d = load_npy((inf / (fs::path(images[i]).stem().string() + "_depth.npy")).string());
    const Tensor z = data::read_depth(sparse[i]);
    REQUIRE(d.numel() == z.numel());
    double sum = 0;
    int64_t n = 0;
    for (int64_t p = 0; p < z.numel(); ++p) {
      const float zp = z.data<float>()[p];
      if (zp > 0.2f && zp < 5.0f) sum += std::fabs(1000.0 * d.data<float>()[p] - 1000.0 * zp), ++n;
    }
    REQUIRE(n > 0);
    CHECK(std::stod(f[std::size_t(col)]) == doctest::Approx(sum / double(n)).epsilon(1e-5));
  }
  // The training run logs the input fit of every validation.
  std::ifstream val(run_dir / "validation.csv");
  REQUIRE(std::getline(val, header));
  CHECK(header.find(",input_mae_mm,input_rmse_mm") != std::string::npos);
}

TEST_CASE("KITTI-style stereo + monocular training with the left/right swap runs and checkpoints") {
  const fs::path d = work() / "kitti";
  ok("synth --mode kitti --output_path " + d.string() +
     " --seed 6 --n_train 4 --n_val 2 --n_test 0 --height 64 --width 208 --samples_per_sequence 4 --quiet");
  const std::string k = (d / "training/kitti/kitti_train_").string();
  for (const char* side : {"left", "right"}) {
    const std::string s = side;
    ok("teachers --method nearest ip_basic --image_path " + k + "images_" + s + ".txt --sparse_depth_path " + k +
       "sparse_depth_" + s + ".txt --output_path " + (d / ("teachers_" + s)).string() + " --output_list_prefix " +
       k + "teacher_output_" + s);
  }
  auto cam = [&](int c) { return kitti_camera_flags(k, c, {"nearest", "ip_basic"}); };
  const fs::path run_dir = work() / "run_kitti";
  ok("train --dataset kitti --supervision_types monocular stereo --augmentation_random_swap" + cam(0) + cam(1) +
     " --n_height 64 --n_width 208 --n_batch 2 --min_pool_sizes_sparse_to_dense_pool 5 7"
     " --max_pool_sizes_sparse_to_dense_pool 9 --max_steps 3 --n_checkpoint 3 --n_summary 3 --quiet"
     " --checkpoint_path " +
     run_dir.string());
  CHECK(count_lines(run_dir / "train_log.csv") == 4);
  CHECK(model::load_checkpoint((run_dir / "last.mondi").string()).meta.at("step") == "3");
  // The log's loss column must be finite.
  std::ifstream log(run_dir / "train_log.csv");
  std::string line;
  std::getline(log, line);
  while (std::getline(log, line)) {
    std::stringstream ss(line);
    std::string step, epoch, loss;
    std::getline(ss, step, ',');
    std::getline(ss, epoch, ',');
    std::getline(ss, loss, ',');
    CHECK(std::isfinite(std::stod(loss)));
  }
}

TEST_CASE("bad input: messages name the flag or file, exit codes are non-zero, checkpoints stay intact") {
  SUBCASE("unknown flag and missing value") {
    Result r = run("train --no_such_flag 3");
    CHECK(r.code != 0);
    CHECK(r.out.find("--no_such_flag") != std::string::npos);
    r = run("eval --range");
    CHECK(r.code != 0);
    CHECK(r.out.find("--range") != std::string::npos);
  }
  SUBCASE("unknown command, and --help everywhere") {
    Result r = run("no-such-command");
    CHECK(r.code != 0);
    CHECK(r.out.find("no-such-command") != std::string::npos);
    for (const char* c : {"train", "eval", "infer", "plot", "teachers", "synth", "import-rgbd", "model-info",
                          "simulate-sparse"}) {
      r = run(std::string(c) + " --help");
      INFO(c << ": " << r.out);
      CHECK(r.code == 0);
      CHECK(r.out.find("usage: mondi") != std::string::npos);
    }
  }
  SUBCASE("train --help shows the defaults of the chosen dataset and of --paper_variants") {
    auto default_of = [](const std::string& help, const std::string& flag) {
      const size_t at = help.find("  " + flag + " ");
      REQUIRE(at != std::string::npos);
      const size_t d = help.find("(default: ", at);
      return help.substr(d + 10, help.find_first_of(";)", d) - d - 10);
    };
    const std::string v = run("train --help").out, k = run("train --dataset kitti --help").out;
    const std::string p = run("train --paper_variants --help").out, kp = run("train --dataset=kitti --paper_variants --help").out;
    CHECK(default_of(v, "--n_height") == "448");
    CHECK(default_of(k, "--n_height") == "320");
    CHECK(default_of(v, "--min_pool_sizes_sparse_to_dense_pool") == "15 17 19 21 23");
    CHECK(default_of(k, "--min_pool_sizes_sparse_to_dense_pool") == "5 7 9 11 13");
    CHECK(default_of(v, "--max_evaluate_depth") == "5");
    CHECK(default_of(v, "--w_sparse_select_ensemble") == "1");
    CHECK(default_of(p, "--w_sparse_select_ensemble") == "0.1");
    CHECK(default_of(kp, "--w_sparse_select_ensemble") == "0.001");
    CHECK(default_of(v, "--ensemble_view_combine") == "min");
    CHECK(default_of(p, "--ensemble_view_combine") == "mean");
    CHECK(default_of(p, "--w_smoothness") == "0.1");
    CHECK(default_of(run("train --paper_variants --no_paper_variants --help").out, "--w_smoothness") == "0");
    Result r = run("train --dataset nyu --checkpoint_path x");
    CHECK(r.code != 0);
    CHECK(r.out.find("--dataset") != std::string::npos);
    r = run("train --ensemble_view_combine median --checkpoint_path x --train_image0_path a --train_sparse_depth0_path b "
            "--train_intrinsics0_path c");
    CHECK(r.code != 0);
    CHECK(r.out.find("--ensemble_view_combine") != std::string::npos);
    CHECK(default_of(v, "--adam_betas") == "0.9 0.999");
    for (const char* betas : {"0.9", "0.9 0.999 0.5", "0.9 1"}) {
      r = run("train --adam_betas " + std::string(betas) + " --checkpoint_path x --train_image0_path a "
              "--train_sparse_depth0_path b --train_intrinsics0_path c");
      INFO(betas << ": " << r.out);
      CHECK(r.code != 0);
      CHECK(r.out.find("--adam_betas") != std::string::npos);
    }
  }
  SUBCASE("missing list file") {
    const fs::path out = work() / "run_missing";
    std::string flags = void_train_flags(out);
    const std::string tr = (void_set() / "training/void/void_train").string();
    const std::string bad = (work() / "does_not_exist.txt").string();
    flags.replace(flags.find(tr + "_pose_60.txt"), (tr + "_pose_60.txt").size(), bad);
    Result r = run("train " + flags + " --max_steps 1 --quiet");
    CHECK(r.code != 0);
    CHECK(r.out.find("does_not_exist.txt") != std::string::npos);
  }
  SUBCASE("a corrupt checkpoint is rejected by eval, infer and --resume, and is not overwritten") {
    const fs::path good = void_run() / "last.mondi";
    const fs::path bad = work() / "corrupt.mondi";
    fs::copy_file(good, bad, fs::copy_options::overwrite_existing);
    {
      std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(std::streamoff(fs::file_size(bad) / 2));
      f.put('\x5a');
      f.put('\xa5');
    }
    const auto bytes_before = fs::file_size(bad);
    const std::string te = (void_set() / "testing/void/void_test").string();
    Result r = run("eval --checkpoint " + bad.string() + " --image_path " + te + "_image_60.txt --sparse_depth_path " +
                   te + "_sparse_depth_60.txt --intrinsics_path " + te + "_intrinsics_60.txt --ground_truth_path " +
                   te + "_ground_truth_60.txt");
    CHECK(r.code != 0);
    CHECK(r.out.find("corrupt.mondi") != std::string::npos);
    r = run("infer --checkpoint " + bad.string() + " --image_list " + te + "_image_60.txt --sparse_depth_list " + te +
            "_sparse_depth_60.txt --intrinsics_list " + te + "_intrinsics_60.txt --output_dir " +
            (work() / "infer_bad").string());
    CHECK(r.code != 0);
    CHECK(r.out.find("corrupt.mondi") != std::string::npos);
    const fs::path resumed = work() / "run_resume_bad";
    r = run("train " + void_train_flags(resumed) + " --max_steps 6 --quiet --resume " + bad.string());
    CHECK(r.code != 0);
    CHECK(r.out.find("corrupt.mondi") != std::string::npos);
    CHECK(fs::file_size(bad) == bytes_before);
    CHECK(!fs::exists(resumed / "last.mondi"));
  }
  SUBCASE("an all-zero sparse map is reported with its file") {
    const fs::path d = work() / "empty_sparse";
    fs::create_directories(d);
    const std::string te = (void_set() / "testing/void/void_test").string();
    Tensor zero = read_depth_image(data::read_path_list(te + "_sparse_depth_60.txt").paths[0]);
    std::fill(zero.data<float>(), zero.data<float>() + zero.numel(), 0.0f);
    write_depth_png((d / "zero.png").string(), zero);
    data::write_path_list((d / "image.txt").string(), {data::read_path_list(te + "_image_60.txt").paths[0]});
    data::write_path_list((d / "sparse.txt").string(), {(d / "zero.png").string()});
    Result r = run("teachers --method nearest --image_path " + (d / "image.txt").string() + " --sparse_depth_path " +
                   (d / "sparse.txt").string() + " --output_path " + (d / "out").string());
    INFO(r.out);
    CHECK(r.code != 0);
    CHECK(r.out.find("zero.png") != std::string::npos);
  }
}

TEST_CASE("teachers: frames run in parallel and write the same bytes as one thread") {
  const std::string s = (void_set() / "training/void/void_train").string();
  auto teachers = [&](int threads) {
    const fs::path out = work() / ("teachers_threads_" + std::to_string(threads));
    const Result r = sh("env OMP_NUM_THREADS=" + std::to_string(threads) + " " + bin() +
                        " teachers --method nearest ip_basic_vio geodesic harmonic --image_path " + s +
                        "_image_30.txt --sparse_depth_path " + s + "_sparse_depth_30.txt --intrinsics_path " + s +
                        "_intrinsics_30.txt --output_path " + out.string());
    INFO(r.out);
    REQUIRE(r.code == 0);
    std::map<std::string, std::string> files;
    for (auto& e : fs::recursive_directory_iterator(out))
      if (e.is_regular_file() && e.path().extension() == ".png") {  // the lists name their own folder
        std::ifstream f(e.path(), std::ios::binary);
        files[fs::relative(e.path(), out).string()] =
            std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      }
    return files;
  };
  const auto one = teachers(1), two = teachers(2);
  CHECK(one.size() == 4 * 6);  // 6 frames × 4 teachers
  CHECK(one == two);
}

TEST_CASE("import-rgbd and simulate-sparse share one corner sampler with the same defaults") {
  const fs::path in = work() / "rgbd_plain", imp = work() / "rgbd_imported", sim = work() / "rgbd_simulated";
  fs::create_directories(in);
  const int H = 48, W = 64;
  std::vector<std::string> images, depths;
  for (int k = 0; k < 3; ++k) {
    Tensor im = Tensor::empty({H, W, 3}), d = Tensor::empty({H, W});
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        for (int c = 0; c < 3; ++c)
          im.data<float>()[(y * W + x) * 3 + c] = float(((x + 2 * k) / 5 + y / 7 + c) % 2 ? 220 : 25);
        d.data<float>()[y * W + x] = x < 3 * W / 4 ? 1.5f + 0.25f * float(k) : 20.0f;  // the right quarter at 20 m
      }
    data::write_image((in / (std::to_string(k) + ".png")).string(), im);
    write_depth_png((in / (std::to_string(k) + "_depth.png")).string(), d, 1000.0);
    images.push_back((in / (std::to_string(k) + ".png")).string());
    depths.push_back((in / (std::to_string(k) + "_depth.png")).string());
  }
  data::write_path_list((work() / "rgbd_images.txt").string(), images);
  data::write_path_list((work() / "rgbd_depths.txt").string(), depths);
  ok("import-rgbd --input " + in.string() + " --output " + imp.string() +
     " --format plain --depth_scale 1000 --fx 50 --fy 50 --cx 32 --cy 24 --n_points 40 --nested_points 15 --quiet");
  ok("simulate-sparse --image_path " + (work() / "rgbd_images.txt").string() + " --depth_path " +
     (work() / "rgbd_depths.txt").string() + " --depth_scale 1000 --n_points 40 --output_path " + sim.string());
  for (int k = 0; k < 3; ++k) {
    CAPTURE(k);
    const Tensor a = data::read_depth((imp / "data/rgbd_plain/sparse_depth" / (std::to_string(k) + ".png")).string());
    const Tensor b = data::read_depth((sim / "sparse_depth" / ("00000" + std::to_string(k) + "-" + std::to_string(k) + ".png")).string());
    CHECK(a.to_vector() == b.to_vector());  // the same points, the same depths
    int n = 0, far = 0;
    for (double v : a.to_vector()) n += v > 0, far += v > 8;
    CHECK(n == 40);
    CHECK(far == 0);  // --max_point_depth 8 by default
  }
  // Every frame is scored by default, and the lists are relative to the folder that holds them.
  CHECK(count_lines(imp / "test_image.txt") == 3);
  CHECK(count_lines(imp / "test_sparse_depth_15.txt") == 3);
  fs::rename(imp, work() / "rgbd_moved");
  CHECK(data::read_path_list((work() / "rgbd_moved/test_sparse_depth.txt").string()).size() == 3);
  fs::rename(sim, work() / "sim_moved");
  CHECK(data::read_path_list((work() / "sim_moved/image.txt").string()).size() == 3);
  // --help states the defaults.
  for (const char* c : {"import-rgbd", "simulate-sparse"}) {
    const std::string help = run(std::string(c) + " --help").out;
    INFO(c << ": " << help);
    CHECK(help.find("--max_point_depth") != std::string::npos);
    CHECK(help.find("(default: 8") != std::string::npos);
    CHECK(help.find("--corner_window") != std::string::npos);
    CHECK(help.find("(default: binomial") != std::string::npos);
  }
  CHECK(run("import-rgbd --help").out.find("(default: all") != std::string::npos);
  Result r = run("simulate-sparse --image_path x --depth_path y --output_path z --corner_window gauss");
  CHECK(r.code == 2);
  CHECK(r.out.find("--corner_window: expected binomial or box, got 'gauss'") != std::string::npos);
}
