// skyforge_toolpath: reads a slicer's G-code (or a CSV path), prints a summary of the toolpath
// (layers, extrusion and travel lengths, bounding boxes, the commands it did not know) and writes
// the parsed path as CSV (sim/include/skyforge/sim/toolpath.h, docs/SIMULATOR.md "Toolpaths
// (G-code)"). Bad input (a malformed line, a missing file, a bad option) exits 2 with a message
// naming it.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "skyforge/common/csv.h"
#include "skyforge/common/json_text.h"
#include "skyforge/common/process.h"
#include "skyforge/sim/toolpath.h"

namespace {

using skyforge::append_json_string;
using skyforge::sim::Toolpath;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::string gcode, csv, out, json;
  double scale = 1.0, speed = 0.0, travel_speed = 0.0, tolerance = 0.1;
};

void add_options(CLI::App& app, Options& o) {
  auto* g = app.add_option("--gcode", o.gcode, "G-code file as a slicer writes it");
  auto* c = app.add_option("--csv", o.csv, "CSV path x,y,z,extrude[,speed] in metres");
  g->excludes(c);
  app.add_option("--scale", o.scale, "Slicer millimetres to metres: m = mm * scale / 1000, > 0 (G-code only)");
  app.add_option("--speed", o.speed, "Print speed, m/s: replaces the feed rate of extruding moves (0: keep)");
  app.add_option("--travel-speed", o.travel_speed, "Travel speed, m/s: replaces the feed rate of travel (0: keep)");
  app.add_option("--tolerance", o.tolerance, "Arc chord tolerance (largest sagitta), slicer mm, > 0");
  app.add_option("-o,--out", o.out, "Write the parsed path as CSV (x,y,z,extrude,speed,e_per_m,layer,line)");
  app.add_option("--json", o.json, "Write the summary as JSON");
}

std::string num(double v) {
  std::string s;
  skyforge::append_csv_field(s, v);
  return s;
}

std::string vec(const Eigen::Vector3d& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

std::string bounds_json(const skyforge::sim::Bounds& b) {
  if (b.empty) return "null";
  return "{\"min\": " + vec(b.min) + ", \"max\": " + vec(b.max) + ", \"size\": " + vec(b.size()) + "}";
}

std::string summary_json(const Toolpath& p, const std::string& source, const std::string& format) {
  std::string j = "{\n  \"source\": ";
  append_json_string(j, source);
  j += ",\n  \"format\": \"" + format + "\"";
  j += ",\n  \"lines\": " + std::to_string(p.lines);
  j += ",\n  \"segments\": " + std::to_string(p.segments.size());
  j += ",\n  \"extruding_segments\": " + std::to_string(p.extruding_segments());
  j += ",\n  \"travel_segments\": " + std::to_string(static_cast<int>(p.segments.size()) - p.extruding_segments());
  j += ",\n  \"arcs\": " + std::to_string(p.arcs);
  j += ",\n  \"retractions\": " + std::to_string(p.retractions);
  j += ",\n  \"unretractions\": " + std::to_string(p.unretractions);
  j += ",\n  \"extrude_length_m\": " + num(p.extrude_length);
  j += ",\n  \"travel_length_m\": " + num(p.travel_length);
  j += ",\n  \"extruded_e_mm\": " + num(p.extruded_e);
  j += ",\n  \"extrude_bounds\": " + bounds_json(p.extrude_bounds);
  j += ",\n  \"bounds\": " + bounds_json(p.bounds);
  j += ",\n  \"layer_source\": \"" + std::string(skyforge::sim::to_string(p.layer_source)) + "\"";
  j += ",\n  \"layer_count\": " + std::to_string(p.layers.size());
  j += ",\n  \"layers\": [";
  for (std::size_t i = 0; i < p.layers.size(); ++i) {
    const auto& l = p.layers[i];
    j += (i ? ",\n    " : "\n    ");
    j += "{\"index\": " + std::to_string(l.index) + ", \"z\": " + num(l.z) + ", \"first_segment\": " +
         std::to_string(l.first_segment) + ", \"last_segment\": " + std::to_string(l.last_segment) +
         ", \"extrude_length_m\": " + num(l.extrude_length) + "}";
  }
  j += p.layers.empty() ? "]" : "\n  ]";
  j += ",\n  \"unknown_commands\": {";
  bool first = true;
  for (const auto& [name, count] : p.unknown_commands) {
    j += first ? "" : ", ";
    first = false;
    append_json_string(j, name);
    j += ": " + std::to_string(count);
  }
  j += "}\n}\n";
  return j;
}

void print_summary(const Toolpath& p, const std::string& source, const std::string& format) {
  const int ext = p.extruding_segments();
  std::printf("toolpath: %s (%s, %d lines)\n", source.c_str(), format.c_str(), p.lines);
  std::printf("segments: %zu (%d extruding, %zu travel), arcs %d, retractions %d, unretractions %d\n",
              p.segments.size(), ext, p.segments.size() - static_cast<std::size_t>(ext), p.arcs, p.retractions,
              p.unretractions);
  if (p.layers.empty()) {
    std::printf("layers: 0\n");
  } else {
    std::printf("layers: %zu (from %s), z %s .. %s m\n", p.layers.size(), skyforge::sim::to_string(p.layer_source),
                num(p.layers.front().z).c_str(), num(p.layers.back().z).c_str());
  }
  std::printf("extrusion: %s m of path, E %s mm; travel: %s m\n", num(p.extrude_length).c_str(),
              num(p.extruded_e).c_str(), num(p.travel_length).c_str());
  auto box = [](const char* what, const skyforge::sim::Bounds& b) {
    if (b.empty) {
      std::printf("bounds (%s): none\n", what);
      return;
    }
    std::printf("bounds (%s): min %s max %s size %s m\n", what, vec(b.min).c_str(), vec(b.max).c_str(),
                vec(b.size()).c_str());
  };
  box("extrusion", p.extrude_bounds);
  box("all moves", p.bounds);
  std::string unknown;
  for (const auto& [name, count] : p.unknown_commands)
    unknown += (unknown.empty() ? "" : ", ") + name + " x" + std::to_string(count);
  std::printf("unknown commands: %s\n", unknown.empty() ? "none" : unknown.c_str());
}

int run(const Options& o, bool scale_given) {
  if (o.gcode.empty() == o.csv.empty()) throw UsageError("give one of --gcode FILE or --csv FILE");
  if (!o.csv.empty() && scale_given) throw UsageError("--scale applies to G-code only (a CSV path is in metres)");
  if (!(o.scale > 0) || !std::isfinite(o.scale)) throw UsageError("--scale must be a number > 0");
  if (!(o.speed >= 0) || !std::isfinite(o.speed)) throw UsageError("--speed must be >= 0");
  if (!(o.travel_speed >= 0) || !std::isfinite(o.travel_speed)) throw UsageError("--travel-speed must be >= 0");
  if (!(o.tolerance > 0) || !std::isfinite(o.tolerance)) throw UsageError("--tolerance must be > 0");
  skyforge::sim::ToolpathOptions opt;
  opt.scale = o.scale;
  opt.print_speed = o.speed;
  opt.travel_speed = o.travel_speed;
  opt.chord_tolerance_mm = o.tolerance;
  Toolpath path;
  const std::string source = o.gcode.empty() ? o.csv : o.gcode;
  const std::string format = o.gcode.empty() ? "csv" : "gcode";
  try {
    path = o.gcode.empty() ? skyforge::sim::read_toolpath_csv_file(o.csv, opt)
                           : skyforge::sim::read_gcode_file(o.gcode, opt);
  } catch (const skyforge::sim::ToolpathError& e) {
    throw UsageError(e.what());
  }
  print_summary(path, source, format);
  if (!o.out.empty()) {
    try {
      skyforge::CsvWriter out(o.out, skyforge::sim::toolpath_csv_columns());
      skyforge::sim::write_toolpath_csv(path, out);
      out.close();
    } catch (const skyforge::CsvError& e) {
      throw UsageError(std::string("--out: ") + e.what());
    }
    std::printf("path written to %s\n", o.out.c_str());
  }
  if (!o.json.empty()) {
    std::ofstream j(o.json);
    j << summary_json(path, source, format);
    j.close();
    if (!j) throw UsageError("--json: cannot write '" + o.json + "'");
    std::printf("summary written to %s\n", o.json.c_str());
  }
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_toolpath: read a slicer's G-code (or a CSV path) into a toolpath, summarise it, write it as CSV"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  Options o;
  add_options(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help (rc 0) or the usage error
    return rc == 0 ? 0 : skyforge::kExitBadInput;
  }
  const bool scale_given = app.count("--scale") > 0;
  return skyforge::run_main<UsageError>("skyforge_toolpath", [&] { return run(o, scale_given); });
}
