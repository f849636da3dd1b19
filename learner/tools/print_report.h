// What skyforge_print writes about one print (sim/print.h): print.json (the metrics), bead.csv
// (the laid bead, one row per control step that laid material), trace.csv (every control step:
// body, tip, reference), layers.csv (the metrics per layer), and the figures as SVG: a top view
// of each layer (the design in grey, the bead coloured by its distance to the design) and a 3-D
// view of the part (the bead in an oblique projection, coloured the same way).
#pragma once

#include <string>

#include "skyforge/sim/print.h"

namespace skyforge::sim::report {

// What the print was, for print.json.
struct PrintInfo {
  std::string source, controller, config, plant;
  double scale = 1.0, speed = 0.0;
  bool wind = false, noise = false;
  std::uint64_t seed = 0;
  double material_kg = 0.0, reference_duration_s = 0.0;
  int clamped_segments = 0;
};

std::string print_json(const PrintResult& r, const PrintInfo& info);
void write_bead_csv(const PrintResult& r, const Toolpath& design, const std::string& path);
void write_trace_csv(const PrintResult& r, const std::string& path);
void write_layers_csv(const PrintResult& r, const std::string& path);
// layer_<n>.svg for each layer and part_3d.svg into dir; the colour scale runs from 0 to
// `error_scale` metres (red beyond). Returns the files written.
std::vector<std::string> write_figures(const PrintResult& r, const Toolpath& design, const std::string& dir,
                                       double error_scale = 0.01);

}  // namespace skyforge::sim::report
