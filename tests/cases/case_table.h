#pragma once
// The rows of a case table (tests/cases/*_cases.h) whose `uses` bit set includes `use`, in table order.
#include <cstddef>
#include <vector>

namespace mondi::cases {

template <class Case, std::size_t N> std::vector<Case> rows_with(const Case (&table)[N], unsigned use) {
  std::vector<Case> v;
  for (const Case& c : table)
    if (c.uses & use) v.push_back(c);
  return v;
}

}  // namespace mondi::cases
