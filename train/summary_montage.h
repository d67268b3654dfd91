#pragma once
// The training summary picture (summaries/step<N>.png): one labelled grid of the maps of one sample —
// image, sparse points, each teacher, distilled depth, winning teacher, monitor Q, student, ground
// truth and the student's error (those that exist) — with a colour bar in metres for the depth
// panels, one for the error, one for Q, and a legend of the winning-teacher colours.
//
// Colour ranges, per summary:
//   depth  the 2nd to 98th percentile (nearest rank) of the valid depths (finite, > 0) of all depth
//          panels of this summary (sparse, teachers, distilled, student, ground truth), so every
//          summary uses its own scene's range; with no valid depth, the network's depth bounds; at
//          least 1 cm wide (engine/montage.h depth_color_range). Near is red.
//   error  |student − ground truth| over the pixels with ground truth, from 0 to the 98th percentile
//          of those errors (at least 1 cm).
//   Q      fixed [0, 1].
// Teacher i is coloured at (i + 0.5)/M of the turbo map in the winning-teacher panel; black = no
// single teacher chosen.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/montage.h"
#include "engine/png.h"
#include "engine/tensor.h"

namespace mondi::train {

struct SummaryMaps {  // one sample; depth-like maps are [H][W] in metres, any of them may be undefined
  Tensor image;       // [H][W][3] with values in [0, 1]
  Tensor sparse, distilled, monitor, student, ground_truth;
  std::vector<Tensor> teachers;
  std::vector<int32_t> winner;              // [H·W] winning teacher, −1 = none (empty: no panel)
  std::vector<std::string> teacher_names;   // empty or one per teacher; else "teacher i"
  int64_t step = 0;
  double fallback_lo = 0.1, fallback_hi = 10;  // depth range when no depth is valid
};

// The depth colour range of a summary, as documented above.
ValueRange summary_depth_range(const SummaryMaps& m);
// The error colour range: [0, max(98th percentile of |student − gt| where gt > 0, 0.01)].
ValueRange summary_error_range(const SummaryMaps& m);
// The panels' labels in the order they are drawn.
std::vector<std::string> summary_panel_labels(const SummaryMaps& m);
// The whole picture; `layout` (optional) receives where each panel went.
Image8 summary_montage(const SummaryMaps& m, MontageLayout* layout = nullptr);

// One inferred frame (`mondi infer --side_by_side`): image | sparse points | predicted depth, and
// ground truth | |prediction − gt| when ground truth is given; labelled, with a depth colour bar (and
// an error bar). One row, or rows of three when the image is wider than 640 pixels.
struct FrameMaps {
  Tensor image;                               // [H][W][3] with values in [0, 1]
  Tensor sparse, prediction, ground_truth;    // [H][W] metres; ground_truth may be undefined
  std::string title;                          // e.g. the frame's name
  double range_lo = 0, range_hi = 0;          // depth colour range; lo ≥ hi: depth_color_range of
                                              // sparse, prediction and ground truth
};
Image8 frame_montage(const FrameMaps& f, MontageLayout* layout = nullptr, ValueRange* depth_range = nullptr);

// Teacher names from the teacher list files, as `mondi teachers` names them ("<prefix>-<method>.txt"
// → "<method>"; a list without '-' gives its file stem). Names that are empty or repeat give
// "teacher i" for every teacher.
std::vector<std::string> teacher_names_from_lists(const std::vector<std::string>& list_paths);

}  // namespace mondi::train
