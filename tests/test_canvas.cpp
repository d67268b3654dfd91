// The picture code: the bitmap font, the canvas, tick choice and colour bars, panel grids, the
// training summary montage and its per-summary colour range, the evaluation montage, line charts and the CSV log reader.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "data_fixture.h"
#include "engine/bitmap_font.h"
#include "engine/canvas.h"
#include "engine/line_chart.h"
#include "engine/montage.h"
#include "train/log_plots.h"
#include "train/eval/congruence.h"
#include "train/eval/eval_montage.h"
#include "train/summary_montage.h"

using namespace mondi;
namespace fs = std::filesystem;
using data::testing::error_of;

namespace {

bool same(Rgb8 a, Rgb8 b) { return a.r == b.r && a.g == b.g && a.b == b.b; }

fs::path tmp_dir() {
  static const data::testing::ScratchFolder dir("test_canvas");
  return dir.path;
}

fs::path write_text(const std::string& name, const std::string& text) {
  const fs::path p = tmp_dir() / name;
  std::ofstream(p) << text;
  return p;
}

Tensor filled(int64_t H, int64_t W, float v) {
  Tensor t = Tensor::zeros({H, W});
  std::fill(t.data<float>(), t.data<float>() + H * W, v);
  return t;
}

}  // namespace

TEST_CASE("font: widths, a known glyph, every printable glyph distinct, '?' for the rest") {
  CHECK(font::text_width("", 1) == 0);
  CHECK(font::text_width("A", 1) == 5);
  CHECK(font::text_width("abc", 1) == 17);  // 3 cells of 6 minus the trailing spacing column
  CHECK(font::text_width("abc", 3) == 51);
  CHECK(font::text_height(2) == 14);
  // 'T': the top row full, then the middle column.
  for (int x = 0; x < 5; ++x) CHECK(font::ink('T', x, 0));
  for (int y = 1; y < 7; ++y)
    for (int x = 0; x < 5; ++x) CHECK(font::ink('T', x, y) == (x == 2));
  for (int y = 0; y < 7; ++y) CHECK(font::glyph(' ')[y] == 0);
  std::set<font::Glyph> seen;
  for (int c = 33; c <= 126; ++c) {
    INFO("character " << char(c));
    const font::Glyph& g = font::glyph(char(c));
    for (uint8_t row : g) CHECK(row < 32);  // 5 bits
    CHECK(seen.insert(g).second);
    bool any = false;
    for (uint8_t row : g) any = any || row != 0;
    CHECK(any);
  }
  CHECK(font::glyph('\n') == font::glyph('?'));
  CHECK(font::glyph(char(200)) == font::glyph('?'));
}

TEST_CASE("canvas: text draws the glyph's pixels at its scale, rectangles and lines clip") {
  Canvas c(20, 20, colors::kWhite);
  CHECK(c.text(1, 2, "T", colors::kBlack, 2) == 10);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) {
      const int gx = (x - 1) / 2, gy = (y - 2) / 2;
      const bool inked = x >= 1 && y >= 2 && font::ink('T', gx, gy);
      INFO(x << "," << y);
      CHECK(same(c.get(x, y), inked ? colors::kBlack : colors::kWhite));
    }
  Canvas r(10, 10, colors::kBlack);
  r.fill_rect(-5, 8, 100, 100, colors::kWhite);  // clipped to rows 8..9
  CHECK(same(r.get(0, 8), colors::kWhite));
  CHECK(same(r.get(9, 9), colors::kWhite));
  CHECK(same(r.get(0, 7), colors::kBlack));
  Canvas l(10, 10, colors::kBlack);
  l.line(0, 0, 9, 9, colors::kWhite);
  for (int i = 0; i < 10; ++i) CHECK(same(l.get(i, i), colors::kWhite));
  CHECK(same(l.get(1, 0), colors::kBlack));
  l.line(-20, 5, 30, 5, colors::kWhite);  // off-canvas ends are clipped, not an error
  CHECK(same(l.get(0, 5), colors::kWhite));
  Image8 grey{2, 2, 1, {10, 20, 30, 40}};
  l.blit(grey, 8, 8);
  CHECK(same(l.get(9, 9), Rgb8{40, 40, 40}));
}

TEST_CASE("ticks: 1-2-5 steps inside the range, labels with the decimals the step needs") {
  CHECK(nice_ticks(0, 1, 6) == std::vector<double>{0, 0.2, 0.4, 0.6000000000000001, 0.8, 1});
  CHECK(nice_step(0.97, 7.93, 8) == 1);
  CHECK(nice_ticks(0.97, 7.93, 8) == std::vector<double>{1, 2, 3, 4, 5, 6, 7});
  CHECK(nice_ticks(-3, 3, 3) == std::vector<double>{-2, 0, 2});
  CHECK(nice_ticks(2, 2, 5) == std::vector<double>{2});
  CHECK(nice_ticks(0, 1e-310, 5).size() == 1);  // too narrow to subdivide: just lo
  CHECK(nice_ticks(1e15, 1e15 + 1, 5).size() == 1);
  CHECK(format_tick(0.6000000000000001, 0.2) == "0.6");
  CHECK(format_tick(5, 1) == "5");
  CHECK(format_tick(0.05, 0.05) == "0.05");
  CHECK(format_value(0.9703) == "0.970");
  CHECK(format_value(7.9349) == "7.93");
  CHECK(format_value(1234.6) == "1235");
}

TEST_CASE("colour bar: ticks at their values' columns, colours from the turbo map, labels apart") {
  ColorBarSpec s;
  s.title = "depth (m)";
  s.lo = 0, s.hi = 1, s.bar_width = 201, s.invert = false;
  ColorBarTicks t;
  Image8 img = draw_colorbar(s, &t);
  CHECK(t.values == std::vector<double>{0, 0.2, 0.4, 0.6000000000000001, 0.8, 1});
  REQUIRE(t.x.size() == 6);
  const int x0 = t.x[0];
  for (std::size_t i = 0; i < t.x.size(); ++i) CHECK(t.x[i] == x0 + int(40 * i));
  // The bar's first row: find it below the title (first pixel in column x0 that is the map's colour).
  Canvas c(img);
  int bar_y = -1;
  for (int y = 0; y < c.height() && bar_y < 0; ++y)
    if (same(c.get(x0, y), colormap_turbo(0.0))) bar_y = y;
  REQUIRE(bar_y > 0);
  CHECK(same(c.get(x0 + 200, bar_y), colormap_turbo(1.0)));
  CHECK(same(c.get(x0 + 100, bar_y), colormap_turbo(0.5)));
  s.invert = true;
  Canvas ci(draw_colorbar(s, &t));
  CHECK(same(ci.get(t.x[0], bar_y), colormap_turbo(1.0)));  // near (lo) is red
  // A narrow bar keeps fewer ticks so the labels never touch.
  s.bar_width = 40;
  draw_colorbar(s, &t);
  CHECK(t.values.size() >= 2);
  CHECK(t.values.size() < 6);
  s.lo = 1, s.hi = 1;
  CHECK(error_of([&] { draw_colorbar(s); }).find("lo < hi") != std::string::npos);
}

TEST_CASE("summary range: the 2nd-98th percentile by nearest rank over every depth panel, valid depths only") {
  train::SummaryMaps m;
  m.student = Tensor::zeros({10, 10});
  for (int i = 0; i < 100; ++i) m.student.data<float>()[i] = float(i + 1);  // 1 .. 100
  // 100 values: p2 is v[round(1.98)] = v[2] = 3, p98 is v[round(97.02)] = v[97] = 98.
  ValueRange r = train::summary_depth_range(m);
  CHECK(r.count == 100);
  CHECK(r.lo == 3);
  CHECK(r.hi == 98);
  // Zeros (missing) and NaN are ignored; one more valid depth in another panel shifts the ranks.
  m.sparse = Tensor::zeros({10, 10});
  m.sparse.data<float>()[0] = 1000;
  m.sparse.data<float>()[1] = NAN;
  m.teachers = {filled(10, 10, 0)};
  r = train::summary_depth_range(m);
  CHECK(r.count == 101);
  CHECK(r.lo == 3);   // v[round(2.0)]
  CHECK(r.hi == 99);  // v[round(98.0)]
  // No valid depth: the fallback bounds; a flat scene: widened to 1 cm.
  train::SummaryMaps empty;
  empty.student = filled(4, 4, 0);
  empty.fallback_lo = 0.2, empty.fallback_hi = 8;
  r = train::summary_depth_range(empty);
  CHECK(r.lo == 0.2);
  CHECK(r.hi == 8);
  train::SummaryMaps flat;
  flat.student = filled(4, 4, 2.0f);
  r = train::summary_depth_range(flat);
  CHECK(r.lo == doctest::Approx(1.995));
  CHECK(r.hi == doctest::Approx(2.005));
  // The error range: 0 to the 98th percentile of |student − gt| over the ground-truth pixels.
  train::SummaryMaps e;
  e.student = filled(10, 10, 1.0f);
  e.ground_truth = Tensor::zeros({10, 10});
  for (int i = 0; i < 50; ++i) e.ground_truth.data<float>()[i] = 1.0f + 0.01f * float(i);  // errors 0 .. 0.49
  r = train::summary_error_range(e);
  CHECK(r.count == 50);
  CHECK(r.lo == 0);
  CHECK(r.hi == doctest::Approx(0.48).epsilon(1e-5));  // v[round(0.98 · 49)] = v[48]
}

TEST_CASE("summary montage: one labelled panel per map of the batch, in a grid of 4 columns, with legends") {
  const int64_t H = 8, W = 12;
  train::SummaryMaps m;
  m.image = Tensor::zeros({H, W, 3});
  std::fill(m.image.data<float>(), m.image.data<float>() + H * W * 3, 0.5f);
  m.sparse = Tensor::zeros({H, W});
  m.sparse.data<float>()[5] = 2.0f;
  m.teachers = {filled(H, W, 1.0f), filled(H, W, 3.0f)};
  m.distilled = filled(H, W, 2.0f);
  m.winner.assign(std::size_t(H * W), 0);
  m.winner[3] = 1, m.winner[4] = -1;
  m.monitor = filled(H, W, 0.5f);
  m.student = filled(H, W, 2.5f);
  m.ground_truth = filled(H, W, 2.0f);
  m.teacher_names = {"nearest", "geodesic"};
  m.step = 7;
  const std::vector<std::string> labels = train::summary_panel_labels(m);
  REQUIRE(labels.size() == 10);  // image, sparse, 2 teachers, distilled, winner, Q, student, gt, error
  CHECK(labels[0] == "image");
  CHECK(labels[1] == "sparse points (1)");
  CHECK(labels[2] == "teacher 0: nearest");
  CHECK(labels[5] == "winning teacher");
  CHECK(labels[6] == "Q (monitor), mean 0.500");
  CHECK(labels[9] == "|student - gt|, MAE 0.500 m");
  MontageLayout lay;
  const Image8 img = train::summary_montage(m, &lay);
  CHECK(lay.columns == 4);
  CHECK(lay.rows == 3);
  REQUIRE(lay.panels.size() == 10);
  // 12 pixels wide: shown 4× (clamp(256 / 12, 1, 4)).
  for (const Rect& r : lay.panels) CHECK((r.w == 48 && r.h == 32));
  CHECK(lay.legends.size() == 4);  // depth bar, error bar, Q bar, teacher legend
  int cell_w = 48;
  for (const std::string& l : labels) cell_w = std::max(cell_w, font::text_width(l, 1));
  CHECK(img.W >= 4 * cell_w + 5 * 4);
  CHECK(lay.panels[1].x - lay.panels[0].x == cell_w + 4);
  CHECK(lay.panels[4].y > lay.panels[0].y + 32);
  // Pixels: the image panel is the image's grey; the winning-teacher panel has teacher 1's colour
  // at pixel 3 and black at pixel 4.
  Canvas c{Image8(img)};
  CHECK(same(c.get(lay.panels[0].x + 1, lay.panels[0].y + 1), Rgb8{128, 128, 128}));
  const Rect w = lay.panels[5];
  CHECK(same(c.get(w.x + 3 * 4 + 1, w.y + 1), colormap_turbo(0.75)));
  CHECK(same(c.get(w.x + 4 * 4 + 1, w.y + 1), colors::kBlack));
  CHECK(same(c.get(w.x + 1, w.y + 1), colormap_turbo(0.25)));
  // The same maps give the same bytes.
  CHECK(train::summary_montage(m).px == img.px);
  // Without ground truth and teachers: image, sparse, Q, student; no error bar, no teacher legend.
  m.ground_truth = Tensor();
  m.teachers.clear();
  m.winner.clear();
  m.distilled = Tensor();
  train::summary_montage(m, &lay);
  CHECK(lay.panels.size() == 4);
  CHECK(lay.legends.size() == 2);
}

TEST_CASE("evaluation montage: one row per frame, closest teacher and beats-all panels, subsampling") {
  constexpr int64_t H = 4, W = 6;
  auto map = [](auto value) {  // value(x, y)
    std::vector<float> v;
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x) v.push_back(float(value(x, y)));
    return Tensor::from({H, W}, v);
  };
  eval::EvalFrame f;
  f.name = "a";
  f.image = Tensor::full({H, W, 3}, 128.0f);
  f.sparse = map([](int64_t x, int64_t y) { return x == 1 && y == 1 ? 2.0 : 0.0; });
  f.ground_truth = map([](int64_t x, int64_t y) { return x == 0 && y == 0 ? 0.0 : 2.0; });  // (0, 0) not counted
  f.student = map([](int64_t, int64_t) { return 2.1; });
  // Left half: teacher 0 is closest and beats the student; right half: teacher 1 is closest, the
  // student beats both.
  f.teachers = {map([](int64_t x, int64_t) { return x < 3 ? 2.05 : 3.0; }),
                map([](int64_t x, int64_t) { return x < 3 ? 3.0 : 2.2; })};
  eval::EvalFrame g = f;
  g.name = "b";
  eval::EvalMontageOptions opt;
  opt.teacher_names = {"nearest", "geodesic"};
  opt.range = eval::kVoidRange;
  opt.title = "run";
  MontageLayout lay;
  const Image8 img = eval::eval_montage({f, g}, opt, &lay);
  CHECK(lay.columns == 9);  // image, sparse, 2 teachers, student, gt, error, closest teacher, beats all
  CHECK(lay.rows == 2);
  REQUIRE(lay.panels.size() == 18);
  for (const Rect& r : lay.panels) CHECK((r.w == W && r.h == H));
  CHECK(lay.legends.size() == 4);  // depth bar, error bar, closest-teacher legend, beats-all legend
  Canvas c{Image8(img)};
  const Rect closest = lay.panels[7], beats = lay.panels[8];
  CHECK(same(c.get(closest.x, closest.y), colors::kBlack));
  CHECK(same(c.get(closest.x + 1, closest.y), colormap_turbo(0.25)));
  CHECK(same(c.get(closest.x + 4, closest.y + 2), colormap_turbo(0.75)));
  CHECK(same(c.get(beats.x, beats.y), colors::kBlack));
  CHECK(same(c.get(beats.x + 1, beats.y), Rgb8{96, 96, 96}));
  CHECK(same(c.get(beats.x + 4, beats.y + 3), colors::kWhite));
  // The white share is congruence's beats-all share: the 12 right-half pixels of 23 counted.
  CHECK(eval::congruence(f.student, f.teachers, f.ground_truth, opt.range).better_than_all ==
        doctest::Approx(12.0 / 23.0));
  CHECK(same(c.get(lay.panels[9].x, lay.panels[9].y), c.get(lay.panels[0].x, lay.panels[0].y)));  // row 2
  CHECK(eval::eval_montage({f, g}, opt).px == img.px);

  // Wider than max_panel_width: every second pixel, and the sparse point at (1, 1) is still drawn.
  opt.max_panel_width = 4;
  eval::eval_montage({f}, opt, &lay);
  REQUIRE(lay.panels.size() == 9);
  for (const Rect& r : lay.panels) CHECK((r.w == 3 && r.h == 2));
  const Image8 small = eval::eval_montage({f}, opt, &lay);
  Canvas cs{Image8(small)};
  CHECK(!same(cs.get(lay.panels[1].x, lay.panels[1].y), Rgb8{48, 48, 48}));

  // No teachers: no closest-teacher or beats-all panel.
  eval::EvalFrame bare = f;
  bare.teachers.clear();
  opt.teacher_names.clear();
  eval::eval_montage({bare}, opt, &lay);
  CHECK(lay.panels.size() == 5);
  CHECK(lay.legends.size() == 2);

  // Bad input names the frame.
  eval::EvalFrame wrong = bare;
  wrong.student = Tensor::full({H, W + 1}, 1.0f);
  CHECK(error_of([&] { eval::eval_montage({wrong}, opt); }).find("frame a: the student's depth") != std::string::npos);
  opt.teacher_names = {"nearest"};
  CHECK(error_of([&] { eval::eval_montage({bare}, opt); }).find("0 teacher maps for 1 teacher names") !=
        std::string::npos);
  CHECK(error_of([&] { eval::eval_montage({}, opt); }).find("no frames") != std::string::npos);
}

TEST_CASE("montage frames are spread evenly over the list") {
  using V = std::vector<std::size_t>;
  CHECK(eval::spread_frames(5, 3) == V{0, 2, 4});
  CHECK(eval::spread_frames(10, 4) == V{0, 3, 6, 9});
  CHECK(eval::spread_frames(40, 4) == V{0, 13, 26, 39});
  CHECK(eval::spread_frames(2, 4) == V{0, 1});
  CHECK(eval::spread_frames(7, 1) == V{0});
  CHECK(eval::spread_frames(0, 3).empty());
}

TEST_CASE("teacher names from the list files") {
  CHECK(train::teacher_names_from_lists({"a/void_train_teacher_output_60-nearest.txt", "b/x-geodesic.txt"}) ==
        std::vector<std::string>{"nearest", "geodesic"});
  CHECK(train::teacher_names_from_lists({"a/kbnet.txt"}) == std::vector<std::string>{"kbnet"});
  CHECK(train::teacher_names_from_lists({"a/p-nearest.txt", "b/q-nearest.txt"}) ==
        std::vector<std::string>{"teacher 0", "teacher 1"});
}

TEST_CASE("line chart: limits and ticks from the data, one row, gaps, log axis") {
  ChartSpec spec;
  spec.integer_x = true;
  ChartInfo info;
  Image8 img = draw_line_chart(spec, {{"a", {1, 2, 3}, {0.5, NAN, 1.5}}, {"b", {}, {}}}, &info);
  CHECK(img.W == 720);
  CHECK(img.H == 420);
  CHECK(info.drawn_series == 1);
  CHECK(info.x_ticks == std::vector<double>{1, 2, 3});
  CHECK(info.y_lo < 0.5);
  CHECK(info.y_hi > 1.5);
  draw_line_chart(spec, {{"one row", {10}, {2}}}, &info);
  CHECK(info.x_lo < 10);
  CHECK(info.x_hi > 10);
  CHECK(info.y_lo < 2);
  spec.log_y = true;
  draw_line_chart(spec, {{"loss", {1, 2}, {1e-5, 2}}}, &info);
  CHECK(info.y_ticks.front() == doctest::Approx(1e-5));
  CHECK(info.y_ticks.back() == doctest::Approx(1));
  CHECK(log_ticks(2, 300) == std::vector<double>{10, 100});
  CHECK(log_ticks(2, 30) == std::vector<double>{2, 5, 10, 20});
  CHECK(log_ticks(1.5, 9) == std::vector<double>{2, 5});
  CHECK(error_of([&] { draw_line_chart(spec, {{"bad", {1, 2}, {1}}}); }).find("'bad'") != std::string::npos);
}

TEST_CASE("CSV logs: numbers, NaN, skipped rows; defects name the file and line") {
  const fs::path good = write_text("good.csv",
                                   "step,loss,skipped,win_teacher0,win_teacher1\n1,0.5,0,0.25,0.75\n2,nan,1\n3,0.25,0,"
                                   "0.5,0.5\n\n");
  const train::CsvLog log = train::read_csv_log(good.string());
  REQUIRE(log.rows.size() == 3);
  CHECK(log.column("loss") == 1);
  CHECK(log.column("nope") == -1);
  CHECK(std::isnan(log.rows[1][1]));
  CHECK(std::isnan(log.rows[1][3]));  // a skipped step logs no selection
  CHECK(log.rows[2][4] == 0.5);
  CHECK(train::plot_losses(log).W == 800);
  CHECK(train::has_teacher_shares(log));
  CHECK(train::plot_teacher_shares(log, {"nearest"}).H == 450);

  auto err = [](const std::string& name, const std::string& text) {
    const fs::path p = write_text(name, text);
    return error_of([&] { train::read_csv_log(p.string()); });
  };
  CHECK(err("empty.csv", "").find("empty.csv: the file is empty") != std::string::npos);
  CHECK(err("header.csv", "step,loss\n").find("header.csv: no rows") != std::string::npos);
  CHECK(err("text.csv", "step,loss\n1,0.5\n2,abc\n").find("text.csv: line 3: column 'loss': 'abc' is not a number") !=
        std::string::npos);
  CHECK(err("short.csv", "step,loss,mae\n1,2\n").find("short.csv: line 2: 2 fields, the header has 3") !=
        std::string::npos);
  CHECK(err("long.csv", "step,loss\n1,2,3\n").find("long.csv: line 2: 3 fields") != std::string::npos);
  CHECK(err("field.csv", "step,loss\n1,\n").find("field.csv: line 2: column 'loss': '' is not a number") !=
        std::string::npos);
  CHECK(err("blank.csv", "step,loss\n1,2\n\n3,4\n").find("blank.csv: line 3: blank line") != std::string::npos);
  CHECK(err("twice.csv", "step,step\n1,2\n").find("twice.csv: line 1: the header names column 'step' twice") !=
        std::string::npos);
  CHECK(error_of([] { train::read_csv_log("/nonexistent/x.csv"); }).find("/nonexistent/x.csv: cannot open") !=
        std::string::npos);
  // Missing columns: named, with the columns that are there.
  const train::CsvLog no_step = train::read_csv_log(write_text("nostep.csv", "loss\n1\n").string());
  CHECK(error_of([&] { train::plot_losses(no_step); }).find("nostep.csv: no 'step' column (columns: loss)") !=
        std::string::npos);
  const train::CsvLog no_metric = train::read_csv_log(write_text("nometric.csv", "step,x\n1,1\n").string());
  CHECK(error_of([&] { train::plot_validation(no_metric); }).find("none of the columns mae_mm") != std::string::npos);
  const train::CsvLog one = train::read_csv_log(write_text("one.csv", "step,mae_mm,rmse_mm\n5,100,200\n").string());
  CHECK(train::plot_validation(one).W == 800);
}
