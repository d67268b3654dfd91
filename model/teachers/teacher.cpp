#include "model/teachers/teacher.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "model/teachers/geodesic_fill.h"
#include "model/teachers/harmonic_fill.h"
#include "model/teachers/ip_basic.h"
#include "model/teachers/nearest_fill.h"

namespace mondi::teachers {

const std::vector<TeacherInfo>& teacher_registry() {
  static const std::vector<TeacherInfo> r = {
      {"nearest", "nearest-neighbour (Voronoi) fill, exact Euclidean", false, nearest_fill},
      {"ip_basic", "IP-Basic (Ku et al. 2018), the paper's kernels (LiDAR density)", false, ip_basic_lidar},
      {"ip_basic_vio", "IP-Basic with larger kernels for VIO density (~0.5%)", false, ip_basic_vio},
      {"geodesic", "image-guided edge-aware fill (geodesic k-nearest blend on the colour image)", true,
       [](const Tensor& s, const Tensor& i, const Tensor& k) { return geodesic_fill(s, i, k); }},
      {"harmonic", "smooth membrane (Laplace equation, sparse points as Dirichlet data)", false,
       [](const Tensor& s, const Tensor& i, const Tensor& k) { return harmonic_fill(s, i, k); }},
  };
  return r;
}

std::vector<std::string> teacher_names() {
  std::vector<std::string> n;
  for (auto& t : teacher_registry()) n.push_back(t.name);
  return n;
}

const TeacherInfo& find_teacher(const std::string& name) {
  std::string known;
  for (auto& t : teacher_registry()) {
    if (t.name == name) return t;
    known += (known.empty() ? "" : ", ") + t.name;
  }
  throw std::invalid_argument("unknown teacher '" + name + "' (known: " + known + ")");
}

int64_t count_sparse_points(const Tensor& sparse) {
  Tensor s = sparse.to(DType::F32);
  const float* z = s.data<float>();
  int64_t c = 0;
  for (int64_t i = 0; i < s.numel(); ++i) c += z[i] > 0.f;
  return c;
}

void check_teacher_inputs(const Tensor& sparse, const Tensor& image, const Tensor& K, const char* what,
                          bool needs_image) {
  const std::string w(what);
  if (!sparse.defined() || sparse.rank() != 2)
    throw std::invalid_argument(w + ": sparse depth must be a [H][W] tensor, got " +
                                (sparse.defined() ? shape_str(sparse.shape()) : std::string("nothing")));
  if (sparse.dtype() != DType::F32) throw std::invalid_argument(w + ": sparse depth must be float32");
  const int64_t H = sparse.dim(0), W = sparse.dim(1);
  if (H < 1 || W < 1) throw std::invalid_argument(w + ": sparse depth is empty (" + shape_str(sparse.shape()) + ")");
  const float* z = sparse.data<float>();
  int64_t points = 0;
  for (int64_t i = 0; i < sparse.numel(); ++i) {
    if (!std::isfinite(z[i]))
      throw std::invalid_argument(w + ": sparse depth has a non-finite value at pixel (" + std::to_string(i / W) +
                                  ", " + std::to_string(i % W) + ")");
    if (z[i] < 0.f)
      throw std::invalid_argument(w + ": sparse depth has a negative value " + std::to_string(z[i]) +
                                  " at pixel (" + std::to_string(i / W) + ", " + std::to_string(i % W) + ")");
    points += z[i] > 0.f;
  }
  if (points == 0) throw std::invalid_argument(w + ": sparse depth has no points (all zero); nothing to complete");
  if (needs_image && !image.defined()) throw std::invalid_argument(w + ": this teacher needs the RGB image");
  if (image.defined()) {
    if (image.rank() != 3 || image.dim(0) != H || image.dim(1) != W || image.dim(2) != 3)
      throw std::invalid_argument(w + ": image must be [" + std::to_string(H) + "][" + std::to_string(W) +
                                  "][3] like the sparse depth, got " + shape_str(image.shape()));
    Tensor im = image.to(DType::F32);
    const float* p = im.data<float>();
    for (int64_t i = 0; i < im.numel(); ++i)
      if (!(p[i] >= 0.f && p[i] <= 255.f))
        throw std::invalid_argument(w + ": image values must be in [0, 255], found " + std::to_string(p[i]));
  }
  if (K.defined()) {
    if (K.rank() != 2 || K.dim(0) != 3 || K.dim(1) != 3)
      throw std::invalid_argument(w + ": intrinsics must be 3x3, got " + shape_str(K.shape()));
    for (double v : K.to_vector())
      if (!std::isfinite(v)) throw std::invalid_argument(w + ": intrinsics contain a non-finite value");
  }
}

}  // namespace mondi::teachers
