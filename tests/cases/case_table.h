#pragma once
// Selecting rows of a case table (tests/cases/*_cases.h) by their `uses` bits.
#include <cstddef>
#include <vector>

namespace mondi::cases {

// The rows whose `uses` include `use`, in table order.
template <class Case, std::size_t N> std::vector<Case> rows_with(const Case (&table)[N], unsigned use) {
  std::vector<Case> v;
  for (const Case& c : table)
    if (c.uses & use) v.push_back(c);
  return v;
}

// The first row whose uses include `use` (a value-initialised row if none), usable in constant
// expressions: the benchmarks take their one shape this way.
template <class Case, std::size_t N> constexpr Case first_with(const Case (&table)[N], unsigned use) {
  for (const Case& c : table)
    if (c.uses & use) return c;
  return Case{};
}

}  // namespace mondi::cases
