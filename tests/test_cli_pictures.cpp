// The pictures the `mondi` program writes, driven as a user runs it: `mondi plot` on a training run's
// logs and on hand-written CSVs (and its errors), and `mondi infer --side_by_side` on a list of frames.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "cli_fixture.h"
#include "engine/png.h"

using namespace mondi;
using namespace mondi::cli_test;
namespace fs = std::filesystem;

namespace {

fs::path write_text(const std::string& name, const std::string& text) {
  const fs::path p = work() / name;
  std::ofstream(p) << text;
  return p;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("mondi plot: charts of a training run's logs") {
  const fs::path& run_dir = void_run();
  const std::string out = ok("plot --run " + run_dir.string() + " --teacher_names nearest geodesic");
  for (const char* name : {"losses.png", "teacher_shares.png", "validation.png"}) {
    INFO(name << "\n" << out);
    const fs::path p = run_dir / "plots" / name;
    REQUIRE(fs::is_regular_file(p));
    const Image8 img = read_png8(p.string());
    CHECK(img.H == 450);
    CHECK(img.W == (std::string(name) == "validation.png" ? 1600 : 800));
    CHECK(out.find(p.string()) != std::string::npos);
  }
  // Deterministic: a second run writes the same bytes.
  const std::string first = bytes_of(run_dir / "plots" / "losses.png");
  ok("plot --run " + run_dir.string() + " --teacher_names nearest geodesic");
  CHECK(bytes_of(run_dir / "plots" / "losses.png") == first);
  CHECK(run("plot --help").out.find("usage: mondi plot") != std::string::npos);
}

TEST_CASE("mondi plot: small, single-row and NaN logs plot; broken ones name file and line") {
  const fs::path dir = work() / "plot_csv";
  fs::create_directories(dir);
  const fs::path tl = write_text("plot_csv/train_log.csv", "step,loss,loss_md,skipped\n1,0.5,0.25,0\n2,nan,nan,1\n"
                                                           "3,0.4,0.2,0\n");
  const fs::path vl = write_text("plot_csv/val.csv", "step,mae_mm,rmse_mm,imae_per_km,irmse_per_km\n10,300,400,70,"
                                                     "120\n");
  const fs::path out = dir / "charts";
  const std::string text = ok("plot --train_log " + tl.string() + " --val_log " + vl.string() + " --output_dir " +
                              out.string() + " --width 400 --height 300");
  CHECK(read_png8((out / "losses.png").string()).W == 400);
  CHECK(read_png8((out / "validation.png").string()).W == 800);
  CHECK(!fs::exists(out / "teacher_shares.png"));
  CHECK(text.find("no win_teacher columns") != std::string::npos);
  // Only a train log, no --output_dir: plots/ beside it.
  ok("plot --train_log " + tl.string());
  CHECK(fs::is_regular_file(dir / "plots" / "losses.png"));

  const fs::path bad = write_text("plot_csv/broken.csv", "step,loss\n1,0.5\n2,0.4,9\n");
  Result r = run("plot --train_log " + bad.string() + " --output_dir " + (dir / "none").string());
  CHECK(r.code == 1);
  CHECK(r.out.find("broken.csv: line 3: 3 fields, the header has 2") != std::string::npos);
  CHECK(!fs::exists(dir / "none"));
  const fs::path empty = write_text("plot_csv/empty.csv", "");
  r = run("plot --val_log " + empty.string());
  CHECK(r.code == 1);
  CHECK(r.out.find("empty.csv: the file is empty") != std::string::npos);
  const fs::path no_step = write_text("plot_csv/no_step.csv", "loss\n1\n");
  r = run("plot --train_log " + no_step.string());
  CHECK(r.code == 1);
  CHECK(r.out.find("no 'step' column") != std::string::npos);
  r = run("plot");
  CHECK(r.code == 1);
  CHECK(r.out.find("--run") != std::string::npos);
  r = run("plot --run " + (dir / "missing_run").string());
  CHECK(r.code == 1);
  CHECK(r.out.find("missing_run") != std::string::npos);
}

TEST_CASE("mondi infer --side_by_side: one labelled PNG per frame, named after its stem") {
  const std::string te = (void_set() / "testing/void/void_test").string();
  const std::string inputs = " --synthetic_weights --image_list " + te + "_image_60.txt --sparse_depth_list " + te +
                             "_sparse_depth_60.txt --intrinsics_list " + te + "_intrinsics_60.txt";
  const fs::path with_gt = work() / "infer_sbs_gt", without = work() / "infer_sbs";
  ok("infer" + inputs + " --side_by_side --ground_truth_list " + te + "_ground_truth_60.txt --output_dir " +
     with_gt.string());
  ok("infer" + inputs + " --side_by_side --output_dir " + without.string());
  for (const char* stem : {"000000", "000001"}) {
    INFO(stem);
    const fs::path a = with_gt / (std::string(stem) + "_side_by_side.png"), b = without / (std::string(stem) + "_side_by_side.png");
    REQUIRE(fs::is_regular_file(a));
    REQUIRE(fs::is_regular_file(b));
    CHECK(fs::is_regular_file(with_gt / (std::string(stem) + "_depth.png")));  // the usual outputs stay
    const Image8 five = read_png8(a.string()), three = read_png8(b.string());
    // 64x96 frames shown at 2x: five panels (image, sparse, prediction, gt, error) or three in one row.
    CHECK(five.W >= 5 * 192);
    CHECK(three.W >= 3 * 192);
    CHECK(three.W < 4 * 192);
    CHECK(five.H > 128);
  }
  // Same inputs, same bytes.
  const std::string first = bytes_of(without / "000000_side_by_side.png");
  ok("infer" + inputs + " --side_by_side --output_dir " + without.string());
  CHECK(bytes_of(without / "000000_side_by_side.png") == first);
  // Without --side_by_side there is none, and a ground-truth list alone is an error.
  const fs::path plain = work() / "infer_plain";
  ok("infer" + inputs + " --output_dir " + plain.string());
  CHECK(!fs::exists(plain / "000000_side_by_side.png"));
  Result r = run("infer" + inputs + " --ground_truth_list " + te + "_ground_truth_60.txt --output_dir " + plain.string());
  CHECK(r.code != 0);
  CHECK(r.out.find("--ground_truth_list") != std::string::npos);
}
