// Fuzz target: toolpath text (G-code as slicers write it, and the CSV path format). Any input
// must either parse into a consistent toolpath or raise ToolpathError; nothing else may escape,
// and what parses must hold together: finite segment ends, layers that partition the segments,
// and a CSV that reads back into the same segments.
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "fuzz.h"
#include "skyforge/sim/toolpath.h"

namespace {

void check(const skyforge::sim::Toolpath& p) {
  double extrude = 0.0;
  for (const auto& s : p.segments) {
    if (!s.start.allFinite() || !s.end.allFinite() || !std::isfinite(s.speed) || !std::isfinite(s.e_per_m)) std::abort();
    if (s.extruding) extrude += s.length();
    if (!p.layers.empty() && (s.layer < 0 || s.layer >= static_cast<int>(p.layers.size()))) std::abort();
  }
  if (std::abs(extrude - p.extrude_length) > 1e-6 * (1.0 + extrude)) std::abort();
  int next = 0;
  for (const auto& l : p.layers) {  // layers partition the segments, in order
    if (l.first_segment != next || l.last_segment < l.first_segment) std::abort();
    next = l.last_segment + 1;
  }
  if (!p.layers.empty() && next != static_cast<int>(p.segments.size())) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  using namespace skyforge::sim;
  try {
    ToolpathOptions o;
    o.scale = 10.0;
    const Toolpath p = parse_gcode_text(text, o, "fuzz");
    check(p);
    // What the writer writes, the reader reads back: the same number of segments.
    std::ostringstream csv;
    {
      skyforge::CsvWriter w(csv, "roundtrip", toolpath_csv_columns());
      write_toolpath_csv(p, w);
    }
    std::istringstream in(csv.str());
    const Toolpath back = parse_toolpath_csv(in, {}, "roundtrip");
    if (back.segments.size() != p.segments.size()) std::abort();
  } catch (const ToolpathError&) {
  }
  try {
    std::istringstream in{std::string(text)};
    check(parse_toolpath_csv(in, {}, "fuzz"));
  } catch (const ToolpathError&) {
  }
  return 0;
}

std::vector<std::string> skyforge_fuzz_seeds() {
  return {"",
          "G21\nG90\nM82\nG92 E0\nG1 Z0.2 F600\nG1 X10 Y0 E1 F1200\nG1 X10 Y10 E2\nG1 E1.5\nG0 X0 Y0\nG1 E2\n",
          ";LAYER_CHANGE\n;Z:0.2\nG1 Z0.2\nG1 X5 E1\n;LAYER_CHANGE\n;Z:0.4\nG1 Z0.4\nG1 X0 E2\n",
          "G91\nM83\nG1 X1 Y1 E0.1 F3000\nG2 X2 Y0 I1 J0 E0.3\nG3 X-2 Y0 R1.5 E0.2\nG20\nG1 X0.1 E0.01\n",
          "G1 X10 Y0 F1200\nG2 X10 Y0 I-5 J0 E3\nG28\nM104 S200\nT0\n",
          "x,y,z,extrude,speed\n0,0,0.1,0,0\n0.1,0,0.1,1,0.2\n0.1,0.1,0.1,1,0.2\n"};
}
