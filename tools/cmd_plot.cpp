// `mondi plot`: line charts of a training run's logs (train/log_plots.h) as PNGs.
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "engine/file_writer.h"
#include "engine/png.h"
#include "tools/command.h"
#include "tools/flags.h"
#include "train/log_plots.h"

namespace {

using namespace mondi;
namespace fs = std::filesystem;

int run(const std::vector<std::string>& args) {
  cli::Flags f("mondi plot",
               "Line charts of a training run's logs. From train_log.csv: <out>/losses.png (loss terms over steps,\n"
               "log scale) and <out>/teacher_shares.png (share of the selected pixels per winning teacher); from\n"
               "validation.csv: <out>/validation.png (MAE, RMSE in mm; iMAE, iRMSE in 1/km). --run DIR reads both\n"
               "from a checkpoint folder (a missing validation.csv there is skipped with a note); --train_log and\n"
               "--val_log name the files instead (or override one of them). A log that cannot be read is an error\n"
               "naming the file and line.");
  std::string run_dir, train_log, val_log, output_dir;
  std::vector<std::string> names;
  int width = 800, height = 450;
  bool linear = false;
  f.add_string("--run", "checkpoint folder of `mondi train` (reads train_log.csv and validation.csv)", &run_dir, "");
  f.add_string("--train_log", "train_log.csv to plot (default: <run>/train_log.csv)", &train_log, "");
  f.add_string("--val_log", "validation CSV to plot (default: <run>/validation.csv, if present)", &val_log, "");
  f.add_string("--output_dir", "folder for the PNGs (default: <run>/plots, or plots/ beside the first log)",
               &output_dir, "");
  f.add_strings("--teacher_names", "names of teachers 0, 1, ... for the selection chart (default: teacher i)", &names,
                {});
  f.add_int("--width", "width of each chart in pixels", &width, 800, cli::between(320, 4096));
  f.add_int("--height", "height of each chart in pixels", &height, 450, cli::between(240, 4096));
  f.add_bool("--linear", "linear instead of logarithmic y axis for the loss terms", &linear, false);
  if (!f.parse(args)) return f.exit_code();

  bool val_optional = false;
  if (!run_dir.empty()) {
    if (!fs::is_directory(run_dir)) throw std::invalid_argument("--run: " + run_dir + " is not a folder");
    if (train_log.empty()) train_log = (fs::path(run_dir) / "train_log.csv").string();
    if (val_log.empty()) val_log = (fs::path(run_dir) / "validation.csv").string(), val_optional = true;
  }
  if (train_log.empty() && val_log.empty())
    throw std::invalid_argument("give --run DIR (a checkpoint folder) or --train_log / --val_log files");
  if (output_dir.empty())
    output_dir = run_dir.empty() ? (fs::path(train_log.empty() ? val_log : train_log).parent_path() / "plots").string()
                                 : (fs::path(run_dir) / "plots").string();
  if (val_optional && !fs::exists(val_log)) {
    std::printf("no %s: no validation chart\n", val_log.c_str());
    val_log.clear();
  }
  // Read every log before writing anything, so a broken one leaves no partial set of charts.
  std::optional<train::CsvLog> tl, vl;
  if (!train_log.empty()) tl = train::read_csv_log(train_log);
  if (!val_log.empty()) vl = train::read_csv_log(val_log);
  const train::PlotSize size{width, height};
  std::vector<std::pair<std::string, Image8>> out;
  if (tl) {
    out.push_back({"losses.png", train::plot_losses(*tl, size, !linear)});
    if (train::has_teacher_shares(*tl))
      out.push_back({"teacher_shares.png", train::plot_teacher_shares(*tl, names, size)});
    else
      std::printf("%s has no win_teacher columns: no selection chart\n", train_log.c_str());
  }
  if (vl) out.push_back({"validation.png", train::plot_validation(*vl, {2 * width, height})});
  fs::create_directories(output_dir);
  remove_stale_temps(output_dir);
  for (const auto& [name, img] : out) {
    const std::string p = (fs::path(output_dir) / name).string();
    write_png8(p, img);
    std::printf("wrote %s (%dx%d)\n", p.c_str(), img.W, img.H);
  }
  return 0;
}

cli::Register reg{"plot", "line charts (PNG) of a run's train_log.csv and validation.csv", run};

}  // namespace
