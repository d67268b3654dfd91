#include "train/data/dataset.h"

#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace mondi::data {
namespace {

template <class F> auto at_line(const PathList& list, int64_t i, F&& f) -> decltype(f(std::string())) {
  try {
    return f(list.paths[std::size_t(i)]);
  } catch (const std::exception& e) {
    throw std::runtime_error(list.where(std::size_t(i)) + ": " + e.what());
  }
}

std::string hw(const Tensor& t) { return std::to_string(t.dim(0)) + "x" + std::to_string(t.dim(1)); }

void check_size(const Tensor& map, const Tensor& image, const PathList& list, int64_t i, const std::string& image_path) {
  if (map.dim(0) != image.dim(0) || map.dim(1) != image.dim(1))
    throw std::runtime_error(list.where(std::size_t(i)) + ": " + list.paths[std::size_t(i)] + " is " + hw(map) +
                             " (HxW) but the image " + image_path + " is " + hw(image));
}

}  // namespace

StreamLists void_reference_lists(const std::string& root, const std::string& split, int density,
                                 const std::vector<std::string>& teacher_models) {
  if (split != "train" && split != "test" && split != "unused")
    throw std::invalid_argument("void_reference_lists: split must be train, test or unused (got '" + split + "')");
  const std::string d = std::to_string(density);
  const std::string dir = std::string(split == "train" ? "training" : "testing") + "/void/void_" + split + "_";
  auto f = [&](const std::string& what) { return resolve_path(root, dir + what + "_" + d + ".txt"); };
  StreamLists l;
  l.image = f("image"), l.sparse_depth = f("sparse_depth"), l.validity_map = f("validity_map");
  l.ground_truth = f("ground_truth"), l.intrinsics = f("intrinsics");
  for (const auto& m : teacher_models) l.teachers.push_back(resolve_path(root, dir + "teacher_output_" + d + "-" + m + ".txt"));
  return l;
}

DatasetConfig kitti_reference_train(const std::string& root, bool nonstatic, const std::vector<std::string>& teacher_models) {
  const std::string dir = std::string("training/kitti/kitti_train_") + (nonstatic ? "nonstatic_" : "");
  auto stream = [&](const std::string& side) {
    auto f = [&](const std::string& what) { return resolve_path(root, dir + what + "_" + side + ".txt"); };
    StreamLists l;
    l.image = f("images"), l.sparse_depth = f("sparse_depth"), l.ground_truth = f("ground_truth");
    l.intrinsics = f("intrinsics"), l.focal_length_baseline = f("focal_length_baseline");
    for (const auto& m : teacher_models) l.teachers.push_back(resolve_path(root, dir + "teacher_output_" + side + "-" + m + ".txt"));
    return l;
  };
  DatasetConfig c;
  c.stream0 = stream("left");
  c.stream1 = stream("right");
  return c;
}

DatasetConfig kitti_reference_val(const std::string& root, const std::vector<std::string>& teacher_models) {
  auto f = [&](const std::string& what) { return resolve_path(root, "validation/kitti/kitti_val_" + what + ".txt"); };
  DatasetConfig c;
  c.stream0.image = f("image"), c.stream0.sparse_depth = f("sparse_depth"), c.stream0.ground_truth = f("ground_truth");
  c.stream0.intrinsics = f("intrinsics");
  for (const auto& m : teacher_models) c.stream0.teachers.push_back(f("teacher_output-" + m));
  c.triplets = false;
  return c;
}

Dataset::Lists Dataset::read_stream(const StreamLists& s, const char* name) {
  const Entries entries = config_.check_files_exist ? Entries::MustExist : Entries::MayBeMissing;
  auto req = [&](const std::string& f, const char* what) {
    if (f.empty()) throw std::runtime_error(std::string("dataset ") + name + ": no " + what + " list given");
    return read_path_list(f, config_.root, entries);
  };
  auto opt = [&](const std::string& f) { return f.empty() ? PathList{} : read_path_list(f, config_.root, entries); };
  Lists l;
  l.image = req(s.image, "image");
  l.sparse_depth = req(s.sparse_depth, "sparse depth");
  l.intrinsics = req(s.intrinsics, "intrinsics");
  l.ground_truth = opt(s.ground_truth);
  l.validity_map = config_.load_validity_maps ? req(s.validity_map, "validity map") : PathList{};
  l.focal_length_baseline = opt(s.focal_length_baseline);
  l.pose = opt(s.pose);
  for (const auto& t : s.teachers) l.teachers.push_back(read_path_list(t, config_.root, entries));
  for (const PathList* p : {&l.sparse_depth, &l.intrinsics, &l.ground_truth, &l.validity_map,
                            &l.focal_length_baseline, &l.pose})
    if (!p->file.empty()) check_aligned(l.image, *p);
  for (const auto& t : l.teachers) check_aligned(l.image, t);
  return l;
}

Dataset::Dataset(DatasetConfig config) : config_(std::move(config)) {
  streams_.push_back(read_stream(config_.stream0, "stream 0"));
  if (config_.stream1) {
    streams_.push_back(read_stream(*config_.stream1, "stream 1"));
    const Lists &a = streams_[0], &b = streams_[1];
    check_aligned(a.image, b.image);
    if (a.teachers.size() != b.teachers.size())
      throw std::runtime_error("dataset: stream 0 has " + std::to_string(a.teachers.size()) +
                               " teacher lists, stream 1 has " + std::to_string(b.teachers.size()));
    if (a.ground_truth.file.empty() != b.ground_truth.file.empty() || a.pose.file.empty() != b.pose.file.empty())
      throw std::runtime_error("dataset: streams 0 and 1 must both have (or both lack) ground-truth and pose lists");
  }
  index_.resize(streams_[0].image.size());
  for (std::size_t i = 0; i < index_.size(); ++i) index_[i] = int64_t(i);
}

std::string Dataset::defect(int64_t i, int stream) const {
  if (i < 0 || i >= size() || stream < 0 || stream >= int(streams_.size()))
    throw std::out_of_range("dataset: sample " + std::to_string(i) + " / stream " + std::to_string(stream) + " out of range");
  const Lists& l = streams_[std::size_t(stream)];
  i = index_[std::size_t(i)];
  auto all_zero = [](const Tensor& t) {
    const float* p = t.data<float>();
    for (int64_t k = 0; k < t.numel(); ++k)
      if (p[k] > 0) return false;
    return true;
  };
  Tensor z = at_line(l.sparse_depth, i, [](const std::string& p) { return read_depth(p); });
  if (all_zero(z)) return l.sparse_depth.where(std::size_t(i)) + ": sparse depth map " + l.sparse_depth.paths[std::size_t(i)] + " has no points";
  for (const auto& t : l.teachers) {
    Tensor m = at_line(t, i, [](const std::string& p) { return read_depth(p); });
    if (all_zero(m)) return t.where(std::size_t(i)) + ": teacher map " + t.paths[std::size_t(i)] + " is all zero (the teacher produced nothing)";
  }
  return {};
}

void Dataset::exclude(const std::vector<int64_t>& samples) {
  std::vector<char> drop(index_.size(), 0);
  for (int64_t s : samples) drop.at(std::size_t(s)) = 1;
  std::vector<int64_t> kept;
  for (std::size_t i = 0; i < index_.size(); ++i)
    if (!drop[i]) kept.push_back(index_[i]);
  index_ = std::move(kept);
}

Sample Dataset::load(int64_t i, int stream) const {
  if (i < 0 || i >= size()) throw std::out_of_range("dataset: sample " + std::to_string(i) + " out of range [0, " +
                                                    std::to_string(size()) + ")");
  if (stream < 0 || stream >= int(streams_.size()))
    throw std::invalid_argument("dataset: stream " + std::to_string(stream) + " requested but the dataset has " +
                                std::to_string(streams_.size()));
  const Lists& l = streams_[std::size_t(stream)];
  Sample s;
  s.index = i;
  i = index_[std::size_t(i)];
  s.stream = stream;
  s.image_path = l.image.paths[std::size_t(i)];
  if (config_.triplets) {
    ImageTriplet t = at_line(l.image, i, [](const std::string& p) { return read_image_triplet(p); });
    s.image_prev = t.prev, s.image = t.cur, s.image_next = t.next;
  } else {
    s.image = at_line(l.image, i, [](const std::string& p) { return read_image(p); });
  }
  if (stereo()) {
    const Lists& o = streams_[std::size_t(1 - stream)];
    s.image_stereo = config_.triplets ? at_line(o.image, i, [](const std::string& p) { return read_image_triplet(p).cur; })
                                      : at_line(o.image, i, [](const std::string& p) { return read_image(p); });
    if (s.image_stereo.dim(0) != s.image.dim(0) || s.image_stereo.dim(1) != s.image.dim(1))
      throw std::runtime_error(o.image.where(std::size_t(i)) + ": stereo image " + o.image.paths[std::size_t(i)] +
                               " is " + hw(s.image_stereo) + " but " + s.image_path + " is " + hw(s.image));
  }
  s.sparse_depth = at_line(l.sparse_depth, i, [](const std::string& p) { return read_depth(p); });
  check_size(s.sparse_depth, s.image, l.sparse_depth, i, s.image_path);
  if (config_.load_validity_maps) {
    s.validity = at_line(l.validity_map, i, [](const std::string& p) { return read_validity(p); });
    check_size(s.validity, s.image, l.validity_map, i, s.image_path);
  } else {
    s.validity = validity_from_depth(s.sparse_depth);
  }
  if (!l.ground_truth.file.empty()) {
    s.ground_truth = at_line(l.ground_truth, i, [](const std::string& p) { return read_depth(p); });
    check_size(s.ground_truth, s.image, l.ground_truth, i, s.image_path);
  }
  if (!l.teachers.empty()) {
    const int64_t H = s.image.dim(0), W = s.image.dim(1);
    s.teachers = Tensor::empty({int64_t(l.teachers.size()), H, W});
    for (std::size_t m = 0; m < l.teachers.size(); ++m) {
      Tensor t = at_line(l.teachers[m], i, [](const std::string& p) { return read_depth(p); });
      check_size(t, s.image, l.teachers[m], i, s.image_path);
      std::memcpy(s.teachers.data<float>() + m * H * W, t.data<float>(), std::size_t(H * W) * sizeof(float));
    }
  }
  s.K = at_line(l.intrinsics, i, [](const std::string& p) { return read_intrinsics(p); });
  if (!l.focal_length_baseline.file.empty())
    s.focal_baseline = at_line(l.focal_length_baseline, i, [](const std::string& p) { return read_focal_baseline(p); });
  if (!l.pose.file.empty()) {
    RelativePoses p = at_line(l.pose, i, [](const std::string& f) { return read_pose_file(f); });
    s.has_pose = true;
    s.T_to_prev = p.to_prev, s.T_to_next = p.to_next;
  }
  return s;
}

}  // namespace mondi::data
