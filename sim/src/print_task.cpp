#include "skyforge/sim/print_task.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace skyforge::sim {
namespace {

Vec3 offset_of(const config::Print& p) {
  return {p.nozzle_offset().x(), p.nozzle_offset().y(), p.nozzle_offset().z()};
}

// G-code writer at scale 1000 (the numbers are metres, F metres per minute).
struct Gcode {
  std::string text = "G21\nG90\nM82\n";
  double e = 0.0;
  double x = 0.0, y = 0.0;
  void line(const char* fmt, double a, double b, double c) {
    char buf[160];
    std::snprintf(buf, sizeof buf, fmt, a, b, c);
    text += buf;
  }
  void climb(double z, double f) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "G1 Z%.6f F%.4f\n", z, f);
    text += buf;
  }
  void travel(double tx, double ty, double f) {
    line("G1 X%.6f Y%.6f F%.4f\n", tx, ty, f);
    x = tx, y = ty;
  }
  void extrude(double tx, double ty, double f) {
    e += std::hypot(tx - x, ty - y);
    char buf[160];
    std::snprintf(buf, sizeof buf, "G1 X%.6f Y%.6f E%.6f F%.4f\n", tx, ty, e, f);
    text += buf;
    x = tx, y = ty;
  }
};

}  // namespace

bool lays_bead(const PrintEpisode& ep, int layer, const Vec3& tip, double standoff) {
  if (layer < 0 || static_cast<std::size_t>(layer) >= ep.path.layers.size()) return layer < 0;
  return std::fabs(tip.z() - ep.path.layers[static_cast<std::size_t>(layer)].z) <= standoff;
}

int print_stage(const config::Experiment& cfg) {
  const std::string& name = cfg.print().stage();
  if (name.empty()) return static_cast<int>(cfg.curriculum().start_stage());
  for (int i = 0; i < cfg.curriculum().stage_size(); ++i)
    if (cfg.curriculum().stage(i).name() == name) return i;
  throw ReferenceError("print.stage: no curriculum stage is named '" + name + "'");
}

PrintEpisode::PrintEpisode(Toolpath design, const ReferenceLimits& limits, double kg, const Vec3& nozzle_offset)
    : path(std::move(design)), reference(path, limits), kg_per_e(kg), offset(nozzle_offset) {}

ReferenceLimits reference_limits(const config::Print& p) {
  ReferenceLimits l;
  l.print_speed = p.print_speed();
  l.min_print_speed = p.min_print_speed();
  l.max_print_speed = p.max_print_speed();
  l.travel_speed = p.travel_speed();
  l.climb_speed = p.climb_speed();
  l.max_accel = p.max_accel();
  l.max_jerk = p.max_jerk();
  l.junction_deviation = p.junction_deviation();
  l.approach_height = p.approach_height();
  l.start_hold = p.start_hold();
  return l;
}

Toolpath raised(const Toolpath& path, double dz) {
  Toolpath out = path;
  const Vec3 up(0, 0, dz);
  for (auto& s : out.segments) {
    s.start += up;
    s.end += up;
  }
  for (auto& l : out.layers) l.z += dz;
  for (Bounds* b : {&out.bounds, &out.extrude_bounds})
    if (!b->empty) {
      b->min += up;
      b->max += up;
    }
  return out;
}

std::shared_ptr<const PrintEpisode> part_episode(const Toolpath& path, const config::Print& print) {
  Toolpath design = raised(path, print.plate_height());
  const ReferenceLimits limits = reference_limits(print);
  // The material per E from the reference's E (which starts at the first extrusion, like the part).
  const Reference probe(design, limits);
  if (!(probe.extruded_e() > 0))
    throw ReferenceError("print: the toolpath's extruding moves carry no E (the slicer's extrusion amounts)");
  return std::make_shared<const PrintEpisode>(std::move(design), limits, print.material() / probe.extruded_e(),
                                              offset_of(print));
}

std::shared_ptr<const PrintEpisode> training_episode(const config::Print& print, Rng& rng) {
  const double pi = std::numbers::pi;
  const double v = rng.uniform(print.train_speed().lo(), print.train_speed().hi());
  const double f = 60.0 * v, f_travel = 60.0 * print.travel_speed();
  const double size = print.train_size();
  Gcode g;
  for (std::uint32_t layer = 0; layer < print.train_layers(); ++layer) {
    const double z = 0.003 * (layer + 1);
    const auto kind = rng.uniform_index(3);
    std::vector<std::pair<double, double>> pts;
    if (kind == 0) {  // polygon: 3-8 corners at random angles and radii
      const int n = 3 + static_cast<int>(rng.uniform_index(6));
      std::vector<double> angles;
      for (int k = 0; k < n; ++k) angles.push_back(rng.uniform(0.0, 2 * pi));
      std::sort(angles.begin(), angles.end());
      for (double a : angles) {
        const double r = 0.5 * size * rng.uniform(0.5, 1.0);
        pts.emplace_back(r * std::cos(a), r * std::sin(a));
      }
      pts.push_back(pts.front());
    } else if (kind == 1) {  // arc of 180-360 degrees as chords of 2 degrees
      const double r = 0.5 * size * rng.uniform(0.5, 1.0), a0 = rng.uniform(0.0, 2 * pi);
      const double sweep = rng.uniform(pi, 2 * pi) * (rng.uniform01() < 0.5 ? 1.0 : -1.0);
      const int n = std::max(8, static_cast<int>(std::fabs(sweep) / (2 * pi / 180)));
      for (int k = 0; k <= n; ++k) {
        const double a = a0 + sweep * k / n;
        pts.emplace_back(r * std::cos(a), r * std::sin(a));
      }
    } else {  // zig-zag infill: 3-6 lines
      const int n = 3 + static_cast<int>(rng.uniform_index(4));
      const double spacing = rng.uniform(0.01, 0.05), half = 0.5 * size * rng.uniform(0.6, 1.0);
      const double theta = rng.uniform(0.0, pi), c = std::cos(theta), s = std::sin(theta);
      for (int k = 0; k < n; ++k) {
        const double across = (k - 0.5 * (n - 1)) * spacing;
        for (double along : k % 2 == 0 ? std::vector<double>{-half, half} : std::vector<double>{half, -half})
          pts.emplace_back(along * c - across * s, along * s + across * c);
      }
    }
    g.climb(z, f_travel);
    g.travel(pts.front().first, pts.front().second, f_travel);
    for (std::size_t k = 1; k < pts.size(); ++k) g.extrude(pts[k].first, pts[k].second, f);
  }
  ToolpathOptions o;
  o.scale = 1000.0;
  o.chord_tolerance_mm = 0.0005;
  const Toolpath path = parse_gcode_text(g.text, o, "training toolpath");
  ReferenceLimits limits = reference_limits(print);
  limits.start_hold = print.train_hold();
  return std::make_shared<const PrintEpisode>(raised(path, print.plate_height()), limits, print.train_kg_per_m(),
                                              offset_of(print));
}

}  // namespace skyforge::sim
