#include "train/schedule.h"

#include <stdexcept>

namespace mondi::train {

PiecewiseSchedule::PiecewiseSchedule(std::vector<double> values, std::vector<int> boundaries, const std::string& flag)
    : values_(std::move(values)), boundaries_(std::move(boundaries)) {
  if (values_.empty()) throw std::invalid_argument(flag + ": needs at least one value");
  if (values_.size() != boundaries_.size())
    throw std::invalid_argument(flag + ": " + std::to_string(values_.size()) + " values but " +
                                std::to_string(boundaries_.size()) + " epoch boundaries");
  for (size_t i = 1; i < boundaries_.size(); ++i)
    if (boundaries_[i] != -1 && boundaries_[i] < boundaries_[i - 1])
      throw std::invalid_argument(flag + ": epoch boundaries must not decrease");
}

double PiecewiseSchedule::at_epoch(int epoch) const {
  size_t pos = 0;
  while (pos + 1 < boundaries_.size() && boundaries_[pos] != -1 && epoch > boundaries_[pos]) ++pos;
  return values_[pos];
}

int PiecewiseSchedule::last_epoch() const { return boundaries_.back() < 0 ? 0 : boundaries_.back(); }

}  // namespace mondi::train
