#include "tools/corner_flags.h"

#include <cstdio>

namespace mondi::cli {

void add_corner_flags(Flags& f, CornerFlags* c) {
  const data::CornerOptions d;
  f.add_int("--min_distance", "minimum distance between chosen corners in pixels", &c->options.min_distance,
            d.min_distance, between(0, 1e4));
  f.add_string("--corner_window",
               "structure-tensor window: binomial (1 4 6 4 1 weights, clipped at the border) or box (unweighted "
               "5x5, no corners within 2 px of the border)",
               &c->window, "binomial");
  f.add_bool("--top_up",
             "when an image has too few spaced corners, fill up to the point count with the remaining corners, then "
             "with other valid pixels by corner response (--no_top_up: corners only)",
             &c->options.top_up, d.top_up);
  f.add_double("--max_point_depth",
               "metres; no sparse point is sampled beyond it (the VOID student predicts at most 8 m, and depth "
               "cameras' far returns are mostly flying pixels); the ground truth keeps every depth; 0 = no cap",
               &c->options.max_depth, d.max_depth, above(0, 1e4).or_value(0));
}

bool finish_corner_flags(CornerFlags* c, const char* program) {
  if (c->window == "binomial") c->options.window = data::CornerWindow::Binomial5;
  else if (c->window == "box") c->options.window = data::CornerWindow::Box5;
  else {
    std::fprintf(stderr, "%s: --corner_window: expected binomial or box, got '%s'\n", program, c->window.c_str());
    return false;
  }
  return true;
}

}  // namespace mondi::cli
