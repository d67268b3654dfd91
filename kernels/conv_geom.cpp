#include "kernels/conv_geom.h"

#include <stdexcept>
#include <utility>

namespace mondi::kernels {

// Out of line and by appends: GCC 12 warns (-Wrestrict, a false positive) about `const char* + std::string`
// concatenations once they are inlined.
void ConvGeom::validate() const {
  if (N < 1 || H < 1 || W < 1 || Cin < 1 || Cout < 1 || KH < 1 || KW < 1 || stride < 1 || pad < 0 || groups < 1 ||
      Cin % groups || Cout % groups || Ho() < 1 || Wo() < 1)
    throw std::invalid_argument("ConvGeom: invalid convolution " + str());
}

std::string ConvGeom::str() const {
  std::string s = "N";
  for (const auto& [sep, v] : {std::pair{"", N}, {" ", H}, {"x", W}, {" ", Cin}, {"->", Cout}, {" k", KH}, {"x", KW},
                               {" s", stride}, {" p", pad}, {" g", groups}})
    s.append(sep).append(std::to_string(v));
  return s;
}

}  // namespace mondi::kernels
