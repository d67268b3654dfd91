#pragma once
// A dataset is a set of index-aligned path lists in the reference layout (docs/reference-behaviour.md §Files).
// VOID: one stream (image triplets, sparse depth, ground truth, K.npy lists, teacher lists).
// KITTI: two streams (left = 0, right = 1), each with its own lists; the stereo partner of a sample
// is the other stream's I_t. Validation/test lists hold single frames (triplets = false).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "train/data/path_list.h"
#include "train/data/sample.h"

namespace mondi::data {

struct StreamLists {  // list files of one camera; empty = not given
  std::string image, sparse_depth, validity_map, ground_truth, intrinsics, focal_length_baseline, pose;
  std::vector<std::string> teachers;  // one list per teacher, in ensemble order
};

struct DatasetConfig {
  StreamLists stream0;                 // VOID, or KITTI left (image_02)
  std::optional<StreamLists> stream1;  // KITTI right (image_03): enables stereo and the L/R swap
  std::string root;                    // relative list entries resolve against this ("": found per list, path_list.h)
  bool triplets = true;                // image lists hold [t-δ | t | t+δ]; false for single frames
  bool load_validity_maps = false;     // reference: v = 1[z > 0]; true reads the validity-map list
  bool check_files_exist = true;       // stat every listed file up front (errors name list and line)
};

// List files as the reference setup scripts name them (docs/reference-behaviour.md §VOID layout, §KITTI layout), under `root`
// (the reference repository root). VOID: split = train | test | unused, density = 150 | 500 | 1500.
StreamLists void_reference_lists(const std::string& root, const std::string& split, int density,
                                 const std::vector<std::string>& teacher_models = {});
// KITTI training streams (left = image_02, right = image_03); nonstatic = the static-frame-filtered lists.
DatasetConfig kitti_reference_train(const std::string& root, bool nonstatic,
                                    const std::vector<std::string>& teacher_models = {});
// KITTI validation (val_selection_cropped, single frames).
DatasetConfig kitti_reference_val(const std::string& root, const std::vector<std::string>& teacher_models = {});

class Dataset {
 public:
  // Reads and cross-checks all lists: required image, sparse depth and intrinsics lists, equal
  // lengths, the same teacher count in both streams. Throws std::runtime_error naming the list file.
  explicit Dataset(DatasetConfig config);

  int64_t size() const { return int64_t(index_.size()); }  // samples in use (after exclude())
  bool stereo() const { return streams_.size() == 2; }
  int n_teachers() const { return int(streams_[0].teachers.size()); }
  bool has_ground_truth() const { return !streams_[0].ground_truth.empty(); }
  bool has_pose() const { return !streams_[0].pose.empty(); }
  const DatasetConfig& config() const { return config_; }

  // Decodes sample i with camera `stream` as "0" (stream 1 needs a stereo dataset). Thread-safe.
  // Errors name the file and its list line; sizes of all maps must match I_t.
  Sample load(int64_t i, int stream = 0) const;

  // Why sample i of `stream` cannot train a student, or "" when it can: its sparse map has no point,
  // or one of its teacher maps is all zero (a teacher that produced nothing). Reads only those maps;
  // the message names the file and its list line.
  std::string defect(int64_t i, int stream = 0) const;
  // Drops the given samples (indices as size() counts them now); the rest keep their order.
  void exclude(const std::vector<int64_t>& samples);
  // The list entry (0-based line order of the lists) that sample i is read from.
  int64_t list_index(int64_t i) const { return index_.at(std::size_t(i)); }

 private:
  struct Lists {
    PathList image, sparse_depth, validity_map, ground_truth, intrinsics, focal_length_baseline, pose;
    std::vector<PathList> teachers;
  };
  Lists read_stream(const StreamLists& s, const char* name);
  DatasetConfig config_;
  std::vector<Lists> streams_;
  std::vector<int64_t> index_;  // sample i is entry index_[i] of every list
};

}  // namespace mondi::data
