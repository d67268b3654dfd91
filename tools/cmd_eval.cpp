// `mondi eval`: scores prediction (or teacher) lists against a ground-truth list with the protocol of
// docs/reference-behaviour.md §Evaluation — MAE, RMSE (mm), iMAE, iRMSE (1/km) per image, then averaged over images.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/colormap.h"
#include "engine/file_reader.h"
#include "engine/file_writer.h"
#include "engine/npy.h"
#include "engine/png.h"
#include "engine/process_group.h"
#include "tools/command.h"
#include "tools/flags.h"
#include "train/data/path_list.h"
#include "model/depth_net_io.h"
#include "train/data/dataset.h"
#include "train/eval/congruence.h"
#include "train/eval/evaluate_model.h"
#include "train/eval/metrics.h"
#include "train/eval/selection_histogram.h"

namespace {

namespace fs = std::filesystem;
using namespace mondi;

Tensor read_map(const std::string& path, double png_scale) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".npy") {
    Tensor t = load_npy(path, DType::F32);
    if (t.rank() == 3 && t.dim(0) == 1) t = t.reshape({t.dim(1), t.dim(2)});
    if (t.rank() == 3 && t.dim(2) == 1) t = t.reshape({t.dim(0), t.dim(1)});
    if (t.rank() != 2) throw std::runtime_error(path + ": expected a [H][W] array, got " + shape_str(t.shape()));
    return t;
  }
  if (ext == ".png") return read_depth_png(path, png_scale);
  throw std::runtime_error(path + ": expected a 16-bit .png depth map or a .npy array");
}

std::string csv_num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6f", v);
  return b;
}

int run(const std::vector<std::string>& args) {
  cli::Flags f("mondi eval",
               "Scores depth predictions against ground truth (the reference protocol): pixels with min < gt < max (strict)\n"
               "and gt > 0; MAE and RMSE in mm, iMAE and iRMSE in 1/km, per image, then the mean over images.\n"
               "Several prediction lists (e.g. every teacher's list) give one summary row each. With --checkpoint the\n"
               "model itself is run on --image_path/--sparse_depth_path/--intrinsics_path (batch 1, full size, no augmentation).\n"
               "--teacher_paths adds a positive-congruence report: the fraction of pixels where the prediction beats\n"
               "every teacher, and per teacher the negative-flip rate (pixels the teacher gets within\n"
               "--congruence_tolerance relative error that the prediction does not). --selection_stats draws the\n"
               "teacher-selection histogram over depth ranges of a trained run (the paper's Fig. 3).\n"
               "Under mpirun -np P the --checkpoint inference is split over the processes; rank 0 writes everything.");
  std::vector<std::string> preds;
  std::string gt_list, range_s, csv, err_dir, root;
  double min_d = -1, max_d = -1, gt_scale = 256, pred_scale = 256, err_max = 0.5;
  std::string ckpt, image_list, sparse_list, K_list, md_file, label, sel_stats, sel_png, cong_csv;
  std::vector<std::string> teacher_lists;
  double tol = 0.05;
  f.add_strings("--prediction_path", "one or more lists of predicted depth maps (.png metres x scale, or .npy metres)",
                &preds, {});
  f.add_string("--ground_truth_path", "list of ground-truth depth maps", &gt_list, "");
  f.add_string("--checkpoint", "evaluate this trained model instead of prediction lists", &ckpt, "");
  f.add_string("--image_path", "with --checkpoint: list of RGB images", &image_list, "");
  f.add_string("--sparse_depth_path", "with --checkpoint: list of sparse depth PNGs", &sparse_list, "");
  f.add_string("--intrinsics_path", "with --checkpoint: list of K files", &K_list, "");
  f.add_strings("--teacher_paths", "teacher output lists for the congruence report", &teacher_lists, {});
  f.add_double("--congruence_tolerance", "relative error under which a pixel counts as right", &tol, 0.05, mondi::cli::above(0, 1000));
  f.add_string("--congruence_csv", "per-image congruence CSV", &cong_csv, "");
  f.add_string("--selection_stats", "selection_stats.csv of a training run: print the table", &sel_stats, "");
  f.add_string("--selection_histogram", "with --selection_stats: write the stacked-bar PNG here", &sel_png, "");
  f.add_string("--append_markdown", "append one markdown table row per evaluated list/model to this file", &md_file, "");
  f.add_string("--label", "row label for --append_markdown (default: the list or checkpoint name)", &label, "");
  f.add_string("--range", "void = (0.2, 5.0) m, kitti = (0, 100) m, or MIN,MAX in metres", &range_s, "void");
  f.add_double("--min_evaluate_depth", "overrides the lower bound of --range (metres, strict)", &min_d, -1, mondi::cli::between(0, 1e4).or_value(-1));
  f.add_double("--max_evaluate_depth", "overrides the upper bound of --range (metres, strict)", &max_d, -1, mondi::cli::above(0, 1e4).or_value(-1));
  f.add_double("--ground_truth_scale", "PNG value per metre of the ground truth (256; 1000 for mm, 5000 TUM)", &gt_scale,
               256, mondi::cli::above(0, 1e7));
  f.add_double("--prediction_scale", "PNG value per metre of the predictions", &pred_scale, 256, mondi::cli::above(0, 1e7));
  f.add_string("--output_csv", "per-image metrics CSV (one row per prediction list and image)", &csv, "");
  f.add_string("--error_map_path",
               "folder for colour-mapped |pred - gt| PNGs, one subfolder per list or checkpoint (black = not evaluated)",
               &err_dir, "");
  f.add_double("--error_map_max", "error (metres) mapped to the top of the colour scale", &err_max, 0.5, mondi::cli::above(0, 1e4));
  f.add_string("--root", "folder that relative paths in the lists resolve against (default: cwd)", &root, "");
  if (!f.parse(args)) return f.exit_code();
  // With several processes (mpirun) the checkpoint's inference is split over them
  // (eval::evaluate_model); everything else, and all output, is rank 0's.
  const ProcessGroup& pg = ProcessGroup::world();
  if (pg.rank() != 0 && ckpt.empty()) return 0;
  if (!sel_stats.empty() && pg.rank() == 0) {
    eval::SelectionStats st = eval::read_selection_stats(sel_stats);
    std::printf("teacher selection by distilled depth (%s):\n%s", sel_stats.c_str(),
                eval::format_selection_table(st, {}).c_str());
    if (!sel_png.empty()) {
      eval::write_selection_histogram(st, sel_png);
      std::printf("histogram: %s (teacher i in colour turbo((i+0.5)/M), bar width ~ pixels in the bin)\n", sel_png.c_str());
    }
    if (preds.empty() && ckpt.empty()) return 0;
  }
  if (gt_list.empty()) throw std::invalid_argument("--ground_truth_path is required (see --help)");
  if (preds.empty() == ckpt.empty())
    throw std::invalid_argument("give either --prediction_path lists or --checkpoint with --image_path (see --help)");
  eval::EvalRange range = eval::parse_eval_range(range_s);
  if (f.was_set("--min_evaluate_depth")) range.min_depth = min_d;
  if (f.was_set("--max_evaluate_depth")) range.max_depth = max_d;
  if (!(range.min_depth >= 0 && range.max_depth > range.min_depth))
    throw std::invalid_argument("--min_evaluate_depth/--max_evaluate_depth: need 0 <= min < max");
  if (!(err_max > 0)) throw std::invalid_argument("--error_map_max must be > 0");

  data::PathList gt = data::read_path_list(gt_list, root);
  // Text outputs are built in memory and written atomically at the end, so an existing file is left
  // untouched by a run that fails; the targets are checked before any work starts.
  for (const auto* p : {&csv, &cong_csv, &md_file})
    if (!p->empty()) check_output_target(*p);
  std::ostringstream out, cong_out;
  std::string md_rows;
  if (!csv.empty())
    out << "prediction_list,index,prediction,ground_truth,n_pixels,mae_mm,rmse_mm,imae_per_km,irmse_per_km,n_nonpositive\n";
  std::vector<Tensor> gt_maps(gt.size());
  if (pg.rank() == 0) {
    std::printf("evaluation range (%.3g, %.3g) m, %zu images\n", range.min_depth, range.max_depth, gt.size());
    std::printf("%-40s %6s %10s %10s %10s %10s\n", "prediction list", "images", "MAE", "RMSE", "iMAE", "iRMSE");
  }
  auto markdown = [&](const std::string& name, const eval::MetricSummary& sm) {
    if (md_file.empty()) return;
    char row[256];
    std::snprintf(row, sizeof row, "| %s | %.2f | %.2f | %.2f | %.2f |\n", (label.empty() ? name : label).c_str(),
                  sm.mean.mae, sm.mean.rmse, sm.mean.imae, sm.mean.irmse);
    md_rows += row;
  };
  std::vector<data::PathList> teachers;
  for (auto& t : teacher_lists) {
    teachers.push_back(data::read_path_list(t, root));
    data::check_aligned(gt, teachers.back());
  }
  if (!cong_csv.empty()) {
    cong_out << "prediction,index,n_pixels,better_than_all,prediction_right";
    for (size_t j = 0; j < teachers.size(); ++j) cong_out << ",teacher" << j << "_right,negative_flip_teacher" << j;
    cong_out << "\n";
  }
  std::vector<eval::Congruence> cong;
  auto add_congruence = [&](const std::string& name, size_t i, const Tensor& p) {
    if (teachers.empty()) return;
    std::vector<Tensor> tm;
    for (auto& t : teachers) tm.push_back(read_map(t.paths[i], pred_scale));
    if (!gt_maps[i].defined()) gt_maps[i] = read_map(gt.paths[i], gt_scale);
    eval::Congruence c = eval::congruence(p, tm, gt_maps[i], range, tol);
    cong.push_back(c);
    if (!cong_csv.empty()) {
      cong_out << name << ',' << i << ',' << c.n_pixels << ',' << csv_num(c.better_than_all) << ','
               << csv_num(c.student_right);
      for (size_t j = 0; j < teachers.size(); ++j)
        cong_out << ',' << csv_num(c.teacher_right[j]) << ',' << csv_num(c.negative_flip[j]);
      cong_out << "\n";
    }
  };
  auto print_congruence = [&](const std::string& name) {
    if (teachers.empty()) return;
    eval::Congruence c = eval::combine(cong);
    std::printf("congruence of %s (tolerance %.0f%%, %lld pixels): beats every teacher on %.2f%%, right on %.2f%%\n",
                name.c_str(), 100 * tol, (long long)c.n_pixels, 100 * c.better_than_all, 100 * c.student_right);
    for (size_t j = 0; j < teachers.size(); ++j)
      std::printf("  vs %-40s teacher right %6.2f%%  negative flips %6.2f%%\n",
                  fs::path(teacher_lists[j]).filename().string().c_str(), 100 * c.teacher_right[j],
                  100 * c.negative_flip[j]);
    cong.clear();
  };
  // <error_map_path>/<stem of the list or checkpoint>/<index>.png: |pred - gt| in turbo, black outside the range.
  auto write_error_map = [&](const std::string& source, size_t i, const Tensor& p) {
    if (err_dir.empty()) return;
    if (!gt_maps[i].defined()) gt_maps[i] = read_map(gt.paths[i], gt_scale);
    Tensor mask;
    Tensor e = eval::abs_error_map(p, gt_maps[i], range, &mask);
    fs::path dir = fs::path(err_dir) / fs::path(source).stem();
    fs::create_directories(dir);
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.png", i);
    write_png8((dir / name).string(), colorize(e, 0.0, err_max, &mask));
  };
  auto print_std = [](const eval::MetricSummary& s) {
    std::printf("%-40s %6s %10.3f %10.3f %10.3f %10.3f\n", "  (std over images)", "", s.std.mae, s.std.rmse, s.std.imae,
                s.std.irmse);
  };
  if (!ckpt.empty()) {
    if (image_list.empty() || sparse_list.empty() || K_list.empty())
      throw std::invalid_argument("--checkpoint needs --image_path, --sparse_depth_path and --intrinsics_path");
    auto net = model::load_depth_net(ckpt);
    data::DatasetConfig dc;
    dc.stream0.image = image_list;
    dc.stream0.sparse_depth = sparse_list;
    dc.stream0.intrinsics = K_list;
    dc.stream0.ground_truth = gt_list;
    dc.root = root;
    dc.triplets = false;
    data::Dataset ds(dc);
    if (ds.size() != int64_t(gt.size())) throw std::runtime_error("--image_path and --ground_truth_path differ in length");
    eval::ModelEvaluation me = eval::evaluate_model(*net, ds, range, true);
    if (pg.rank() != 0) return 0;
    for (size_t i = 0; i < me.predictions.size(); ++i) {
      const auto& m = me.per_image[i];
      if (!csv.empty())
        out << ckpt << ',' << i << ",," << gt.paths[i] << ',' << m.n_pixels << ',' << csv_num(m.mae) << ','
            << csv_num(m.rmse) << ',' << csv_num(m.imae) << ',' << csv_num(m.irmse) << ',' << m.n_nonpositive << '\n';
      add_congruence(ckpt, i, me.predictions[i]);
      write_error_map(ckpt, i, me.predictions[i]);
    }
    const auto& s = me.summary;
    std::printf("%-40s %6lld %10.3f %10.3f %10.3f %10.3f\n", fs::path(ckpt).filename().string().c_str(),
                (long long)s.n_images, s.mean.mae, s.mean.rmse, s.mean.imae, s.mean.irmse);
    print_std(s);
    print_congruence(ckpt);
    markdown(ckpt, s);
  }
  for (const auto& pl : preds) {
    data::PathList pred = data::read_path_list(pl, root);
    data::check_aligned(gt, pred);
    std::vector<eval::DepthMetrics> per;
    int64_t nonpos = 0;
    for (std::size_t i = 0; i < gt.size(); ++i) {
      if (!gt_maps[i].defined()) gt_maps[i] = read_map(gt.paths[i], gt_scale);
      Tensor p = read_map(pred.paths[i], pred_scale);
      if (p.shape() != gt_maps[i].shape())
        throw std::runtime_error(pred.where(i) + ": prediction " + shape_str(p.shape()) + " differs from ground truth " +
                                 shape_str(gt_maps[i].shape()) + " (" + gt.where(i) + ")");
      eval::DepthMetrics m;
      try {
        m = eval::evaluate_depth(p, gt_maps[i], range);
      } catch (const std::exception& e) {
        throw std::runtime_error(pred.where(i) + ": " + e.what());
      }
      per.push_back(m);
      nonpos += m.n_nonpositive;
      add_congruence(pl, i, p);
      if (!csv.empty())
        out << pl << ',' << i << ',' << pred.paths[i] << ',' << gt.paths[i] << ',' << m.n_pixels << ','
            << csv_num(m.mae) << ',' << csv_num(m.rmse) << ',' << csv_num(m.imae) << ',' << csv_num(m.irmse) << ','
            << m.n_nonpositive << '\n';
      write_error_map(pl, i, p);
    }
    eval::MetricSummary s = eval::summarize(per);
    std::printf("%-40s %6lld %10.3f %10.3f %10.3f %10.3f\n", fs::path(pl).filename().string().c_str(),
                (long long)s.n_images, s.mean.mae, s.mean.rmse, s.mean.imae, s.mean.irmse);
    print_std(s);
    print_congruence(pl);
    markdown(fs::path(pl).filename().string(), s);
    if (s.n_skipped)
      std::fprintf(stderr, "mondi eval: %s: %lld images have no ground truth inside the range and are not averaged\n",
                   pl.c_str(), (long long)s.n_skipped);
    if (nonpos) {
      std::fprintf(stderr, "mondi eval: %s: %lld evaluated pixels have a prediction <= 0 (inverse metrics are infinite)\n",
                   pl.c_str(), (long long)nonpos);
    }
  }
  if (!csv.empty()) write_file_atomic(csv, out.str(), {.make_parents = true});
  if (!cong_csv.empty()) write_file_atomic(cong_csv, cong_out.str(), {.make_parents = true});
  if (!md_file.empty()) {
    // Appending = the old table plus the new rows, replaced as a whole.
    std::string old;
    if (fs::exists(md_file)) old = read_file_bytes(md_file, uint64_t(1) << 28, "--append_markdown");
    write_file_atomic(md_file, old + md_rows, {.make_parents = true});
  }
  std::printf("units: MAE, RMSE in mm; iMAE, iRMSE in 1/km\n");
  if (!csv.empty()) std::printf("per-image metrics: %s\n", csv.c_str());
  return 0;
}

cli::Register reg{"eval", "MAE/RMSE/iMAE/iRMSE of prediction or teacher lists vs ground truth (the reference protocol)", run,
                  true};

}  // namespace
