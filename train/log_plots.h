#pragma once
// Charts of a training run's logs (`mondi plot`): the loss terms of train_log.csv, the validation
// metrics of validation.csv and the share of the selected pixels each teacher won, all over steps
// (column layouts: Trainer::log_row and Trainer::run in train/trainer.cpp).
#include <string>
#include <vector>

#include "engine/line_chart.h"
#include "engine/png.h"

namespace mondi::train {

// A CSV log of numbers under a header line.
struct CsvLog {
  std::string path;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;  // one value per column ("nan" and "inf" read as such)
  int column(const std::string& name) const;  // index, or −1 when absent
  std::vector<double> values(int column) const;
};

// Reads `path`. Errors (std::runtime_error, "<path>: line <n>: ...") for a missing or empty file, a
// header with an empty or repeated name, a row whose field count differs from the header's, a field
// that is not a number, a blank line followed by more rows, and a log with no rows. One exception to
// the field count: a train_log.csv row with skipped = 1 may lack the trailing win_teacher fields (the
// trainer logs no selection for a step it skipped); they read as NaN.
CsvLog read_csv_log(const std::string& path);

struct PlotSize {
  int width = 800, height = 450;
};

// Loss terms (loss, loss_md, loss_co, loss_st, loss_sm, loss_sz; those present and not all zero)
// over step, on a logarithmic y axis unless log_y is false. Needs the columns step and loss.
Image8 plot_losses(const CsvLog& train_log, PlotSize size = {}, bool log_y = true);
// MAE and RMSE (mm) beside iMAE and iRMSE (1/km) over step; needs step and at least one metric.
Image8 plot_validation(const CsvLog& val_log, PlotSize size = {});
// win_teacher<i> over step, named by `names` (else "teacher i"); needs step and one win_teacher column.
Image8 plot_teacher_shares(const CsvLog& train_log, const std::vector<std::string>& names, PlotSize size = {});
// Whether a log has win_teacher columns.
bool has_teacher_shares(const CsvLog& train_log);

}  // namespace mondi::train
