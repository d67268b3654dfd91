// `mondi eval`: scores prediction (or teacher) lists against a ground-truth list with the protocol of
// docs/reference-behaviour.md §Evaluation — MAE, RMSE (mm), iMAE, iRMSE (1/km) per image, then averaged over images.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/colormap.h"
#include "engine/file_reader.h"
#include "engine/file_writer.h"
#include "engine/image_file.h"
#include "engine/npy.h"
#include "engine/png.h"
#include "engine/process_group.h"
#include "model/depth_net_io.h"
#include "tools/command.h"
#include "tools/flags.h"
#include "train/data/dataset.h"
#include "train/data/path_list.h"
#include "train/eval/congruence.h"
#include "train/eval/eval_montage.h"
#include "train/eval/evaluate_model.h"
#include "train/eval/metrics.h"
#include "train/eval/selection_histogram.h"
#include "train/summary_montage.h"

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
  if (has_image_extension(path)) return read_depth_image(path, png_scale);
  throw std::runtime_error(path + ": expected a 16-bit .png/.pgm depth map or a .npy array");
}

std::string csv_num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6f", v);
  return b;
}

const char* kDescription =
    "Scores depth predictions against ground truth (the reference protocol): pixels with min < gt < max (strict)\n"
    "and gt > 0; MAE and RMSE in mm, iMAE and iRMSE in 1/km, per image, then the mean over images.\n"
    "Several prediction lists (e.g. every teacher's list) give one summary row each. With --checkpoint the\n"
    "model itself is run on --image_path/--sparse_depth_path/--intrinsics_path (batch 1, full size, no augmentation),\n"
    "and also scored against its own input points (the same metrics where the sparse depth is inside the range):\n"
    "a model far from the depth it was given is not anchored to it, whatever the ground truth says.\n"
    "--teacher_paths adds a positive-congruence report: the fraction of pixels where the prediction beats\n"
    "every teacher, and per teacher the negative-flip rate (pixels the teacher gets within\n"
    "--congruence_tolerance relative error that the prediction does not). --selection_stats draws the\n"
    "teacher-selection histogram over depth ranges of a trained run (the paper's Fig. 3). --montage draws a few\n"
    "of the frames, one row each, beside the teachers and the ground truth.\n"
    "Under mpirun -np P the --checkpoint inference is split over the processes; rank 0 writes everything.";

struct EvalOptions {
  std::vector<std::string> prediction_lists;
  std::string ground_truth_list, checkpoint, image_list, sparse_list, intrinsics_list, root;
  std::vector<std::string> teacher_lists;
  double congruence_tolerance = 0.05;
  std::string congruence_csv, selection_stats, selection_png, markdown_file, label, range, output_csv, error_map_dir;
  std::string montage;
  int montage_frames = 4;
  double min_depth = -1, max_depth = -1, gt_scale = 256, pred_scale = 256, error_map_max = 0.5;
};

void add_flags(cli::Flags& f, EvalOptions& o) {
  f.add_strings("--prediction_path", "one or more lists of predicted depth maps (.png metres x scale, or .npy metres)",
                &o.prediction_lists, {});
  f.add_string("--ground_truth_path", "list of ground-truth depth maps", &o.ground_truth_list, "");
  f.add_string("--checkpoint", "evaluate this trained model instead of prediction lists", &o.checkpoint, "");
  f.add_string("--image_path", "with --checkpoint: list of RGB images", &o.image_list, "");
  f.add_string("--sparse_depth_path", "with --checkpoint: list of sparse depth PNGs", &o.sparse_list, "");
  f.add_string("--intrinsics_path", "with --checkpoint: list of K files", &o.intrinsics_list, "");
  f.add_strings("--teacher_paths", "teacher output lists for the congruence report", &o.teacher_lists, {});
  f.add_double("--congruence_tolerance", "relative error under which a pixel counts as right", &o.congruence_tolerance,
               0.05, cli::above(0, 1000));
  f.add_string("--congruence_csv", "per-image congruence CSV", &o.congruence_csv, "");
  f.add_string("--selection_stats", "selection_stats.csv of a training run: print the table", &o.selection_stats, "");
  f.add_string("--selection_histogram", "with --selection_stats: write the stacked-bar PNG here", &o.selection_png, "");
  f.add_string("--append_markdown", "append one markdown table row per evaluated list/model to this file",
               &o.markdown_file, "");
  f.add_string("--label", "row label for --append_markdown (default: the list or checkpoint name)", &o.label, "");
  f.add_string("--range", "void = (0.2, 5.0) m, kitti = (0, 100) m, or MIN,MAX in metres", &o.range, "void");
  f.add_double("--min_evaluate_depth", "overrides the lower bound of --range (metres, strict)", &o.min_depth, -1,
               cli::between(0, 1e4).or_value(-1));
  f.add_double("--max_evaluate_depth", "overrides the upper bound of --range (metres, strict)", &o.max_depth, -1,
               cli::above(0, 1e4).or_value(-1));
  f.add_double("--ground_truth_scale", "PNG value per metre of the ground truth (256; 1000 for mm, 5000 TUM)",
               &o.gt_scale, 256, cli::above(0, 1e7));
  f.add_double("--prediction_scale", "PNG value per metre of the predictions", &o.pred_scale, 256, cli::above(0, 1e7));
  f.add_string("--output_csv", "per-image metrics CSV (one row per prediction list and image)", &o.output_csv, "");
  f.add_string("--error_map_path",
               "folder for colour-mapped |pred - gt| PNGs: <folder>/<list stem, or run folder-checkpoint stem>/<frame>.png, "
               "the frame named after its ground truth path (black = not evaluated)",
               &o.error_map_dir, "");
  f.add_double("--error_map_max", "error (metres) mapped to the top of the colour scale", &o.error_map_max, 0.5,
               cli::above(0, 1e4));
  f.add_string("--montage",
               "with --checkpoint: a PNG of --montage_frames frames spread over the list, one row each: image, sparse "
               "points, every --teacher_paths teacher, the model, ground truth, |model - gt|, the teacher closest to "
               "the ground truth and where the model beats every teacher (frames wider than 320 px are subsampled)",
               &o.montage, "");
  f.add_int("--montage_frames", "frames in --montage", &o.montage_frames, 4, cli::between(1, 64));
  f.add_string("--root", data::kRootFlagHelp, &o.root, "");
}

// Everything a run reports, per evaluated source (a prediction list or the checkpoint): the summary line,
// the per-image CSV rows, the congruence against the teachers, error maps and a markdown row. Text
// outputs are built in memory and written atomically at the end, so a run that fails leaves existing
// files untouched.
class Report {
 public:
  Report(const EvalOptions& o, eval::EvalRange range) : o_(o), range_(range) {
    gt_ = data::read_path_list(o.ground_truth_list, o.root);
    for (const auto* p : {&o.output_csv, &o.congruence_csv, &o.markdown_file, &o.montage})
      if (!p->empty()) check_output_target(*p);
    gt_maps_.resize(gt_.size());
    if (!o.output_csv.empty())
      csv_ << "prediction_list,index,prediction,ground_truth,n_pixels,mae_mm,rmse_mm,imae_per_km,irmse_per_km,"
              "n_nonpositive,input_points,input_mae_mm,input_rmse_mm\n";
    for (auto& t : o.teacher_lists) {
      teachers_.push_back(data::read_path_list(t, o.root));
      data::check_aligned(gt_, teachers_.back());
    }
    if (!o.congruence_csv.empty()) {
      cong_csv_ << "prediction,index,n_pixels,better_than_all,prediction_right";
      for (size_t j = 0; j < teachers_.size(); ++j) cong_csv_ << ",teacher" << j << "_right,negative_flip_teacher" << j;
      cong_csv_ << "\n";
    }
  }

  const data::PathList& ground_truth_list() const { return gt_; }
  const Tensor& ground_truth(size_t i) {
    if (!gt_maps_[i].defined()) gt_maps_[i] = read_map(gt_.paths[i], o_.gt_scale);
    return gt_maps_[i];
  }
  const eval::EvalRange& range() const { return range_; }

  void print_header() const {
    std::printf("evaluation range (%.3g, %.3g) m, %zu images\n", range_.min_depth, range_.max_depth, gt_.size());
    std::printf("%-40s %6s %10s %10s %10s %10s\n", "prediction list", "images", "MAE", "RMSE", "iMAE", "iRMSE");
  }

  // Image i of `source` (prediction map `pred`, read from `pred_path`, "" for the checkpoint): its CSV
  // row, congruence and error map. `input`: the metrics against the model's sparse input (checkpoints only).
  void add_image(const std::string& source, size_t i, const std::string& pred_path, const Tensor& pred,
                 const eval::DepthMetrics& m, const eval::DepthMetrics* input = nullptr) {
    if (!o_.output_csv.empty()) {
      csv_ << source << ',' << i << ',' << pred_path << ',' << gt_.paths[i] << ',' << m.n_pixels << ',' << csv_num(m.mae)
           << ',' << csv_num(m.rmse) << ',' << csv_num(m.imae) << ',' << csv_num(m.irmse) << ',' << m.n_nonpositive;
      if (input) csv_ << ',' << input->n_pixels << ',' << csv_num(input->mae) << ',' << csv_num(input->rmse) << '\n';
      else csv_ << ",,,\n";
    }
    add_congruence(source, i, pred);
    write_error_map(source, i, pred);
  }

  // The summary line (with the std over images), the congruence summary and the markdown row of `source`.
  // `input`: the same metrics against the model's own sparse points (checkpoints only).
  void finish_source(const std::string& source, const std::string& markdown_name, const eval::MetricSummary& s,
                     const eval::MetricSummary* input = nullptr) {
    std::printf("%-40s %6lld %10.3f %10.3f %10.3f %10.3f\n", fs::path(source).filename().string().c_str(),
                (long long)s.n_images, s.mean.mae, s.mean.rmse, s.mean.imae, s.mean.irmse);
    std::printf("%-40s %6s %10.3f %10.3f %10.3f %10.3f\n", "  (std over images)", "", s.std.mae, s.std.rmse, s.std.imae,
                s.std.irmse);
    if (input)
      std::printf("%-40s %6s %10.3f %10.3f %10.3f %10.3f\n", "  (against its input points)", "", input->mean.mae,
                  input->mean.rmse, input->mean.imae, input->mean.irmse);
    print_congruence(source);
    // Notes of the source's images (where its error maps went), after its rows so the table stays whole.
    std::fputs(notes_.c_str(), stdout);
    notes_.clear();
    if (!o_.markdown_file.empty()) {
      char row[256];
      std::snprintf(row, sizeof row, "| %s | %.2f | %.2f | %.2f | %.2f |\n",
                    (o_.label.empty() ? markdown_name : o_.label).c_str(), s.mean.mae, s.mean.rmse, s.mean.imae,
                    s.mean.irmse);
      markdown_rows_ += row;
    }
  }

  void write_outputs() {
    if (!o_.output_csv.empty()) write_file_atomic(o_.output_csv, csv_.str(), {.make_parents = true});
    if (!o_.congruence_csv.empty()) write_file_atomic(o_.congruence_csv, cong_csv_.str(), {.make_parents = true});
    if (!o_.markdown_file.empty()) {
      // Appending = the old table plus the new rows, replaced as a whole.
      std::string old;
      if (fs::exists(o_.markdown_file)) old = read_file_bytes(o_.markdown_file, uint64_t(1) << 28, "--append_markdown");
      write_file_atomic(o_.markdown_file, old + markdown_rows_, {.make_parents = true});
    }
    std::printf("units: MAE, RMSE in mm; iMAE, iRMSE in 1/km\n");
    if (!o_.output_csv.empty()) std::printf("per-image metrics: %s\n", o_.output_csv.c_str());
  }

 private:
  void add_congruence(const std::string& source, size_t i, const Tensor& pred) {
    if (teachers_.empty()) return;
    std::vector<Tensor> tm;
    for (auto& t : teachers_) tm.push_back(read_map(t.paths[i], o_.pred_scale));
    eval::Congruence c = eval::congruence(pred, tm, ground_truth(i), range_, o_.congruence_tolerance);
    cong_.push_back(c);
    if (!o_.congruence_csv.empty()) {
      cong_csv_ << source << ',' << i << ',' << c.n_pixels << ',' << csv_num(c.better_than_all) << ','
                << csv_num(c.student_right);
      for (size_t j = 0; j < teachers_.size(); ++j)
        cong_csv_ << ',' << csv_num(c.teacher_right[j]) << ',' << csv_num(c.negative_flip[j]);
      cong_csv_ << "\n";
    }
  }

  void print_congruence(const std::string& source) {
    if (teachers_.empty()) return;
    eval::Congruence c = eval::combine(cong_);
    std::printf("congruence of %s (tolerance %.0f%%, %lld pixels): beats every teacher on %.2f%%, right on %.2f%%\n",
                source.c_str(), 100 * o_.congruence_tolerance, (long long)c.n_pixels, 100 * c.better_than_all,
                100 * c.student_right);
    for (size_t j = 0; j < teachers_.size(); ++j)
      std::printf("  vs %-40s teacher right %6.2f%%  negative flips %6.2f%%\n",
                  fs::path(o_.teacher_lists[j]).filename().string().c_str(), 100 * c.teacher_right[j],
                  100 * c.negative_flip[j]);
    cong_.clear();
  }

  // <error_map_path>/<source>/<frame>.png: |pred - gt| in turbo, black outside the range. <source> is the
  // list's stem, or <folder>-<stem> of a checkpoint (two runs' last.mondi differ by their folder); a name
  // two sources of one run would share gets "-2", "-3", ...; <frame> is the ground truth's frame_stems name.
  void write_error_map(const std::string& source, size_t i, const Tensor& pred) {
    if (o_.error_map_dir.empty()) return;
    if (frame_names_.empty()) frame_names_ = data::frame_stems(gt_.paths, "--ground_truth_path");
    auto [it, added] = error_map_folders_.try_emplace(source);
    if (added) {
      const fs::path s(source);
      std::string name = s.stem().string();
      if (s.extension() == ".mondi" && !s.parent_path().filename().empty())
        name = s.parent_path().filename().string() + "-" + name;
      const std::string base = name;
      for (int k = 2; used_folder_names_.count(name); ++k) name = base + "-" + std::to_string(k);
      used_folder_names_.insert(name);
      it->second = fs::path(o_.error_map_dir) / name;
      if (fs::exists(it->second))
        std::fprintf(stderr, "eval: replacing the error maps in %s\n", it->second.string().c_str());
      notes_ += "error maps of " + source + " -> " + it->second.string() + "\n";
    }
    Tensor mask;
    Tensor e = eval::abs_error_map(pred, ground_truth(i), range_, &mask);
    const fs::path file = it->second / (frame_names_[i] + ".png");
    fs::create_directories(file.parent_path());
    write_png8(file.string(), colorize(e, 0.0, o_.error_map_max, &mask));
  }

  const EvalOptions& o_;
  eval::EvalRange range_;
  data::PathList gt_;
  std::vector<Tensor> gt_maps_;
  std::vector<data::PathList> teachers_;
  std::vector<eval::Congruence> cong_;
  std::ostringstream csv_, cong_csv_;
  std::string markdown_rows_;
  std::string notes_;
  std::vector<std::string> frame_names_;
  std::map<std::string, fs::path> error_map_folders_;
  std::set<std::string> used_folder_names_;
};

// --montage: the frames eval::spread_frames picks, with their teachers (eval_montage.h).
void write_montage(const EvalOptions& o, const data::Dataset& ds, Report& report, const eval::ModelEvaluation& me) {
  const data::PathList& gt = report.ground_truth_list();
  const std::vector<std::string> names = data::frame_stems(gt.paths, "--ground_truth_path");
  std::vector<data::PathList> teachers;
  for (const auto& t : o.teacher_lists) teachers.push_back(data::read_path_list(t, o.root));
  eval::EvalMontageOptions mo;
  if (!o.teacher_lists.empty()) mo.teacher_names = train::teacher_names_from_lists(o.teacher_lists);
  mo.range = report.range();
  const fs::path ck(o.checkpoint);
  mo.title = (ck.parent_path().filename().empty() ? "" : ck.parent_path().filename().string() + "/") +
             ck.filename().string();
  std::vector<eval::EvalFrame> frames;
  for (std::size_t i : eval::spread_frames(gt.size(), std::size_t(o.montage_frames))) {
    const data::Sample s = ds.load(int64_t(i));
    eval::EvalFrame f;
    f.name = names[i];
    f.image = s.image;
    f.sparse = s.sparse_depth;
    f.student = me.predictions[i];
    f.ground_truth = report.ground_truth(i);
    for (const auto& t : teachers) f.teachers.push_back(read_map(t.paths[i], o.pred_scale));
    frames.push_back(std::move(f));
  }
  write_png8(o.montage, eval::eval_montage(frames, mo));
  std::printf("montage of %zu frames: %s\n", frames.size(), o.montage.c_str());
}

// Runs the checkpoint on the image, sparse-depth and intrinsics lists (split over the processes under
// mpirun) and reports it on rank 0.
void evaluate_checkpoint(const EvalOptions& o, Report& report) {
  if (o.image_list.empty() || o.sparse_list.empty() || o.intrinsics_list.empty())
    throw mondi::cli::UsageError("--checkpoint needs --image_path, --sparse_depth_path and --intrinsics_path");
  auto net = model::load_depth_net(o.checkpoint);
  data::DatasetConfig dc;
  dc.stream0.image = o.image_list;
  dc.stream0.sparse_depth = o.sparse_list;
  dc.stream0.intrinsics = o.intrinsics_list;
  dc.stream0.ground_truth = o.ground_truth_list;
  dc.root = o.root;
  dc.triplets = false;
  data::Dataset ds(dc);
  if (ds.size() != int64_t(report.ground_truth_list().size()))
    throw std::runtime_error("--image_path and --ground_truth_path differ in length");
  eval::ModelEvaluation me = eval::evaluate_model(*net, ds, report.range(), true);
  if (ProcessGroup::world().rank() != 0) return;
  for (size_t i = 0; i < me.predictions.size(); ++i)
    report.add_image(o.checkpoint, i, "", me.predictions[i], me.per_image[i], &me.per_image_input[i]);
  report.finish_source(o.checkpoint, o.checkpoint, me.summary, &me.summary_input);
  // After the summary and the congruence, so that the metrics table stays in one piece.
  if (!o.montage.empty()) write_montage(o, ds, report, me);
}

// Scores one list of prediction maps against the ground truth.
void evaluate_list(const EvalOptions& o, const std::string& list, Report& report) {
  const data::PathList& gt = report.ground_truth_list();
  data::PathList pred = data::read_path_list(list, o.root);
  data::check_aligned(gt, pred);
  std::vector<eval::DepthMetrics> per;
  int64_t nonpos = 0;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    const Tensor& g = report.ground_truth(i);
    Tensor p = read_map(pred.paths[i], o.pred_scale);
    if (p.shape() != g.shape())
      throw std::runtime_error(pred.where(i) + ": prediction " + shape_str(p.shape()) + " differs from ground truth " +
                               shape_str(g.shape()) + " (" + gt.where(i) + ")");
    eval::DepthMetrics m;
    try {
      m = eval::evaluate_depth(p, g, report.range());
    } catch (const std::exception& e) {
      throw std::runtime_error(pred.where(i) + ": " + e.what());
    }
    per.push_back(m);
    nonpos += m.n_nonpositive;
    report.add_image(list, i, pred.paths[i], p, m);
  }
  eval::MetricSummary s = eval::summarize(per);
  report.finish_source(list, fs::path(list).filename().string(), s);
  if (s.n_skipped)
    std::fprintf(stderr, "mondi eval: %s: %lld images have no ground truth inside the range and are not averaged\n",
                 list.c_str(), (long long)s.n_skipped);
  if (nonpos)
    std::fprintf(stderr, "mondi eval: %s: %lld evaluated pixels have a prediction <= 0 (inverse metrics are infinite)\n",
                 list.c_str(), (long long)nonpos);
}

int run(const std::vector<std::string>& args) {
  EvalOptions o;
  cli::Flags f("mondi eval", kDescription);
  add_flags(f, o);
  if (!f.parse(args)) return f.exit_code();
  // With several processes (mpirun) the checkpoint's inference is split over them
  // (eval::evaluate_model); everything else, and all output, is rank 0's.
  const ProcessGroup& pg = ProcessGroup::world();
  if (pg.rank() != 0 && o.checkpoint.empty()) return 0;
  if (!o.selection_stats.empty() && pg.rank() == 0) {
    eval::SelectionStats st = eval::read_selection_stats(o.selection_stats);
    std::printf("teacher selection by distilled depth (%s):\n%s", o.selection_stats.c_str(),
                eval::format_selection_table(st, {}).c_str());
    if (!o.selection_png.empty()) {
      eval::write_selection_histogram(st, o.selection_png);
      std::printf("histogram: %s (teacher i in colour turbo((i+0.5)/M), bar width ~ pixels in the bin)\n",
                  o.selection_png.c_str());
    }
    if (o.prediction_lists.empty() && o.checkpoint.empty()) return 0;
  }
  if (o.ground_truth_list.empty()) throw mondi::cli::UsageError("--ground_truth_path is required (see --help)");
  if (!o.montage.empty() && o.checkpoint.empty()) throw mondi::cli::UsageError("--montage needs --checkpoint (see --help)");
  if (o.prediction_lists.empty() == o.checkpoint.empty())
    throw std::invalid_argument("give either --prediction_path lists or --checkpoint with --image_path (see --help)");
  eval::EvalRange range = eval::parse_eval_range(o.range);
  if (f.was_set("--min_evaluate_depth")) range.min_depth = o.min_depth;
  if (f.was_set("--max_evaluate_depth")) range.max_depth = o.max_depth;
  if (!(range.min_depth >= 0 && range.max_depth > range.min_depth))
    throw mondi::cli::UsageError("--min_evaluate_depth/--max_evaluate_depth: need 0 <= min < max");

  Report report(o, range);
  if (pg.rank() == 0) report.print_header();
  if (!o.checkpoint.empty()) {
    evaluate_checkpoint(o, report);
    if (pg.rank() != 0) return 0;
  }
  for (const auto& list : o.prediction_lists) evaluate_list(o, list, report);
  report.write_outputs();
  return 0;
}

cli::Register reg{"eval", "MAE/RMSE/iMAE/iRMSE of prediction or teacher lists vs ground truth (the reference protocol)", run,
                  true};

}  // namespace
