#include "print_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "skyforge/common/csv.h"
#include "skyforge/common/json_text.h"

namespace skyforge::sim::report {
namespace {

std::string num(double v) {
  std::string s;
  append_csv_field(s, v);
  return s;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + path);
}

// Distance of p to the design's extruding segments of `layer`.
double design_distance(const Toolpath& design, int layer, const Vec3& p) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& s : design.segments)
    if (s.extruding && s.layer == layer) d = std::min(d, point_segment_distance(p, s.start, s.end));
  return d;
}

// 0 -> blue, 1/3 -> green, 2/3 -> yellow, 1 -> red (beyond: red).
std::string colour(double x) {
  x = std::clamp(x, 0.0, 1.0);
  const double stops[4][3] = {{40, 90, 200}, {40, 170, 80}, {230, 200, 40}, {210, 40, 40}};
  const double u = x * 3.0;
  const int i = std::min(2, static_cast<int>(u));
  const double f = u - i;
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(stops[i][0] + f * (stops[i + 1][0] - stops[i][0])),
                static_cast<int>(stops[i][1] + f * (stops[i + 1][1] - stops[i][1])),
                static_cast<int>(stops[i][2] + f * (stops[i + 1][2] - stops[i][2])));
  return buf;
}

std::string legend(double x0, double y0, double error_scale) {
  std::string s;
  for (int i = 0; i < 20; ++i)
    s += "<rect x=\"" + num(x0 + 8 * i) + "\" y=\"" + num(y0) + "\" width=\"8\" height=\"10\" fill=\"" +
         colour(i / 19.0) + "\"/>";
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "<text x=\"%g\" y=\"%g\" font-size=\"11\">0</text><text x=\"%g\" y=\"%g\" font-size=\"11\">%g mm "
                "or more from the design</text>",
                x0, y0 + 24, x0 + 130, y0 + 24, error_scale * 1000);
  return s + buf;
}

}  // namespace

std::string print_json(const PrintResult& r, const PrintInfo& info) {
  const DepositionReport& d = r.deposition;
  std::string j = "{";
  bool first = true;
  auto key = [&](const char* name) {
    j += first ? "\n  \"" : ",\n  \"";
    first = false;
    j += name;
    j += "\": ";
  };
  auto text = [&](const char* name, const std::string& v) { key(name), append_json_string(j, v); };
  auto number = [&](const char* name, double v) { key(name), j += num(v); };
  auto flag = [&](const char* name, bool v) { key(name), j += v ? "true" : "false"; };
  text("source", info.source);
  text("controller", info.controller);
  text("config", info.config);
  text("plant", info.plant);
  number("scale", info.scale);
  number("speed_m_s", info.speed);
  flag("wind", info.wind);
  flag("noise", info.noise);
  key("seed"), j += std::to_string(info.seed);
  number("layers", r.layers);
  number("layers_completed", r.layers_completed);
  number("mean_deposition_error_m", d.mean_error);
  number("p95_deposition_error_m", d.p95_error);
  number("max_deposition_error_m", d.max_error);
  number("coverage", d.coverage);
  number("linear_density_error", d.linear_density_error);
  number("linear_density_bias", d.linear_density_bias);
  number("material_kg", r.fed_kg);
  number("material_laid_kg", r.laid_kg);
  number("material_lost_kg", r.lost_kg);
  number("part_material_kg", info.material_kg);
  number("payload_left_kg", r.payload_left_kg);
  number("print_time_s", r.print_time_s);
  number("reference_duration_s", info.reference_duration_s);
  number("crashes", r.end == PrintEnd::kCrash ? 1 : 0);
  number("mean_tracking_error_m", r.mean_tracking_error);
  number("max_tracking_error_m", r.max_tracking_error);
  number("design_length_m", d.design_length);
  number("bead_length_m", d.bead_length);
  number("bead_samples", d.samples);
  number("speed_clamped_segments", info.clamped_segments);
  key("per_layer");
  j += "[";
  for (std::size_t i = 0; i < d.layers.size(); ++i) {
    const auto& l = d.layers[i];
    j += (i ? ",\n    " : "\n    ");
    j += "{\"layer\": " + std::to_string(l.layer) + ", \"z\": " + num(l.z) + ", \"mean_error_m\": " + num(l.mean_error) +
         ", \"p95_error_m\": " + num(l.p95_error) + ", \"max_error_m\": " + num(l.max_error) +
         ", \"coverage\": " + num(l.coverage) + ", \"design_length_m\": " + num(l.design_length) +
         ", \"bead_length_m\": " + num(l.bead_length) + "}";
  }
  j += d.layers.empty() ? "]" : "\n  ]";
  j += "\n}\n";
  return j;
}

void write_bead_csv(const PrintResult& r, const Toolpath& design, const std::string& path) {
  CsvWriter out(path, {"t_s", "x0", "y0", "z0", "x", "y", "z", "layer", "mass_kg", "length_m", "design_kg_per_m",
                       "error_m"});
  for (const BeadSegment& b : r.bead)
    out.row(b.t, b.a.x(), b.a.y(), b.a.z(), b.b.x(), b.b.y(), b.b.z(), b.layer, b.mass, (b.b - b.a).norm(),
            b.design_kg_per_m, design_distance(design, b.layer, b.b));
  out.close();
}

void write_trace_csv(const PrintResult& r, const std::string& path) {
  static const std::vector<std::string> columns{
      "t_s",       "body_x",    "body_y", "body_z",  "tip_x",      "tip_y", "tip_z",     "ref_x",           "ref_y",
      "ref_z",     "tip_speed", "ref_speed", "fed_kg", "laid_kg", "payload_kg", "layer", "extruding", "tracking_error_m"};
  CsvWriter out(path, columns);
  for (const PrintStep& s : r.steps)
    out.row(s.t, s.body.x(), s.body.y(), s.body.z(), s.tip.x(), s.tip.y(), s.tip.z(), s.reference.x(), s.reference.y(),
            s.reference.z(), s.tip_speed, s.reference_speed, s.fed_kg, s.laid_kg, s.payload_kg, s.layer, s.extruding,
            (s.tip - s.reference).norm());
  out.close();
}

void write_layers_csv(const PrintResult& r, const std::string& path) {
  CsvWriter out(path, {"layer", "z", "design_length_m", "bead_length_m", "mean_error_m", "p95_error_m", "max_error_m",
                       "coverage", "samples"});
  for (const auto& l : r.deposition.layers)
    out.row(l.layer, l.z, l.design_length, l.bead_length, l.mean_error, l.p95_error, l.max_error, l.coverage, l.samples);
  out.close();
}

std::vector<std::string> write_figures(const PrintResult& r, const Toolpath& design, const std::string& dir,
                                       double error_scale) {
  std::vector<std::string> files;
  const double W = 640, H = 640, margin = 40;
  // Top views, one per layer, at one scale for all (the part's extrusion bounds).
  const Bounds& b = design.extrude_bounds;
  const double span = std::max({b.size().x(), b.size().y(), 1e-3}) * 1.1;
  const double cx = 0.5 * (b.min.x() + b.max.x()), cy = 0.5 * (b.min.y() + b.max.y());
  const double k = (W - 2 * margin) / span;
  auto px = [&](const Vec3& p) { return margin + (W - 2 * margin) / 2 + (p.x() - cx) * k; };
  auto py = [&](const Vec3& p) { return margin + (H - 2 * margin) / 2 - (p.y() - cy) * k; };
  for (const auto& layer : design.layers) {
    std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(W) + "\" height=\"" + num(H + 40) +
                      "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    const auto& ld = r.deposition.layers[static_cast<std::size_t>(layer.index)];
    char title[256];
    std::snprintf(title, sizeof title,
                  "layer %d (z %.3f m): bead mean %.1f mm, p95 %.1f mm from the design, coverage %.1f %%", layer.index,
                  layer.z, ld.mean_error * 1000, ld.p95_error * 1000, ld.coverage * 100);
    svg += "<text x=\"10\" y=\"20\" font-size=\"13\">" + std::string(title) + "</text>\n";
    for (const auto& s : design.segments)
      if (s.extruding && s.layer == layer.index)
        svg += "<line x1=\"" + num(px(s.start)) + "\" y1=\"" + num(py(s.start)) + "\" x2=\"" + num(px(s.end)) +
               "\" y2=\"" + num(py(s.end)) + "\" stroke=\"#bbbbbb\" stroke-width=\"6\" stroke-linecap=\"round\"/>\n";
    for (const auto& bs : r.bead)
      if (bs.layer == layer.index) {
        const double e = design_distance(design, bs.layer, 0.5 * (bs.a + bs.b));
        svg += "<line x1=\"" + num(px(bs.a)) + "\" y1=\"" + num(py(bs.a)) + "\" x2=\"" + num(px(bs.b)) + "\" y2=\"" +
               num(py(bs.b)) + "\" stroke=\"" + colour(e / error_scale) + "\" stroke-width=\"2\"/>\n";
      }
    // A scale bar of 5 cm.
    svg += "<line x1=\"" + num(margin) + "\" y1=\"" + num(H - 10) + "\" x2=\"" + num(margin + 0.05 * k) + "\" y2=\"" +
           num(H - 10) + "\" stroke=\"black\" stroke-width=\"2\"/><text x=\"" + num(margin) + "\" y=\"" + num(H + 4) +
           "\" font-size=\"11\">5 cm</text>\n";
    svg += legend(W - 300, H - 16, error_scale) + "\n</svg>\n";
    const std::string f = dir + "/layer_" + std::to_string(layer.index) + ".svg";
    write_file(f, svg);
    files.push_back(f);
  }
  // The part in 3-D: an isometric projection, the height exaggerated so that the part stands
  // a third as tall as it is wide (the factor is in the title).
  const double spacing = design.layers.size() > 1 ? design.layers[1].z - design.layers[0].z : 0.0;
  const double height = std::max(1e-6, b.size().z() + spacing);
  const double exaggerate = std::max(1.0, 0.33 * span / height);
  const double c30 = std::cos(M_PI / 6), s30 = std::sin(M_PI / 6);
  auto u = [&](const Vec3& p) { return ((p.x() - cx) - (p.y() - cy)) * c30; };
  auto v = [&](const Vec3& p) { return ((p.x() - cx) + (p.y() - cy)) * s30 + p.z() * exaggerate; };
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  auto extend = [&](const Vec3& p) {
    umin = std::min(umin, u(p)), umax = std::max(umax, u(p));
    vmin = std::min(vmin, v(p)), vmax = std::max(vmax, v(p));
  };
  for (const auto& s : design.segments)
    if (s.extruding) extend(s.start), extend(s.end);
  for (const auto& bs : r.bead) extend(bs.a), extend(bs.b);
  const double k3 = (W - 2 * margin) / std::max({umax - umin, vmax - vmin, 1e-3});
  auto qx = [&](const Vec3& p) { return margin + (u(p) - umin) * k3; };
  auto qy = [&](const Vec3& p) { return H - margin - (v(p) - vmin) * k3; };
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(W) + "\" height=\"" + num(H + 40) +
                    "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  char title[256];
  std::snprintf(title, sizeof title,
                "the part, %d layers (height x%.0f): bead mean %.1f mm, p95 %.1f mm, coverage %.1f %%",
                static_cast<int>(design.layers.size()), exaggerate, r.deposition.mean_error * 1000,
                r.deposition.p95_error * 1000, r.deposition.coverage * 100);
  svg += "<text x=\"10\" y=\"20\" font-size=\"13\">" + std::string(title) + "</text>\n";
  for (const auto& bs : r.bead) {
    const double e = design_distance(design, bs.layer, 0.5 * (bs.a + bs.b));
    svg += "<line x1=\"" + num(qx(bs.a)) + "\" y1=\"" + num(qy(bs.a)) + "\" x2=\"" + num(qx(bs.b)) + "\" y2=\"" +
           num(qy(bs.b)) + "\" stroke=\"" + colour(e / error_scale) + "\" stroke-width=\"1.5\"/>\n";
  }
  svg += legend(W - 300, H + 10, error_scale) + "\n</svg>\n";
  const std::string f = dir + "/part_3d.svg";
  write_file(f, svg);
  files.push_back(f);
  return files;
}

}  // namespace skyforge::sim::report
