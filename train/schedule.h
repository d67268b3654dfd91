#pragma once
// Piecewise-constant schedules with the reference's rule (docs/reference-behaviour.md §Schedule): epochs are 1-based and at the
// start of epoch e, while e > boundary[pos], pos advances. So values[k] applies to epochs
// boundary[k−1]+1 … boundary[k], and the run lasts boundary.back() epochs.
//   VOID: learning_rates 5e-4 2e-4 5e-5, learning_schedule 15 20 50
// A boundary of −1 (the reference's augmentation schedule "-1") means "never switch".
#include <string>
#include <vector>

namespace mondi::train {

class PiecewiseSchedule {
 public:
  PiecewiseSchedule() = default;
  // Throws naming `flag` when the lists differ in length, are empty, or boundaries decrease.
  PiecewiseSchedule(std::vector<double> values, std::vector<int> boundaries, const std::string& flag);
  double at_epoch(int epoch) const;  // 1-based
  int last_epoch() const;            // boundary.back() (or 0 when it is −1)
  const std::vector<double>& values() const { return values_; }
  const std::vector<int>& boundaries() const { return boundaries_; }

 private:
  std::vector<double> values_;
  std::vector<int> boundaries_;
};

}  // namespace mondi::train
