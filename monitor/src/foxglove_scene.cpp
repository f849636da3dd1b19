#include "skyforge/monitor/foxglove_scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "skyforge/common/json_text.h"

namespace skyforge::monitor {
namespace {

constexpr std::size_t kStride = 7;          // Evaluation.trajectory: t, x, y, z, target (or reference) x, y, z
constexpr double kBeadRedAtM = 0.010;       // the bead's colour scale: green 0 .. red at 10 mm
constexpr const char* kFrame = "world";

struct Rgba {
  double r, g, b, a;
};

std::string num(double v) { return std::isfinite(v) ? fmt::format("{}", v) : "0"; }
std::string vec3(double x, double y, double z) {
  return "{\"x\":" + num(x) + ",\"y\":" + num(y) + ",\"z\":" + num(z) + "}";
}
std::string color(const Rgba& c) {
  return "{\"r\":" + num(c.r) + ",\"g\":" + num(c.g) + ",\"b\":" + num(c.b) + ",\"a\":" + num(c.a) + "}";
}
std::string time_json(std::uint64_t ns) {
  return "{\"sec\":" + std::to_string(ns / 1000000000u) + ",\"nsec\":" + std::to_string(ns % 1000000000u) + "}";
}
const std::string kIdentityPose = "{\"position\":{\"x\":0,\"y\":0,\"z\":0},\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}";

// One LinePrimitive: type 0 LINE_STRIP, 2 LINE_LIST; per-vertex colours when `colors` is given.
std::string line(int type, const std::vector<std::array<double, 3>>& pts, const Rgba& c, double thickness,
                 const std::vector<Rgba>* colors = nullptr) {
  std::string s = "{\"type\":" + std::to_string(type) + ",\"pose\":" + kIdentityPose + ",\"thickness\":" + num(thickness) +
                  ",\"scale_invariant\":false,\"points\":[";
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (i) s += ',';
    s += vec3(pts[i][0], pts[i][1], pts[i][2]);
  }
  s += "],\"color\":" + color(c) + ",\"colors\":[";
  if (colors)
    for (std::size_t i = 0; i < colors->size(); ++i) {
      if (i) s += ',';
      s += color((*colors)[i]);
    }
  return s + "],\"indices\":[]}";
}
void join(std::string& s, const std::vector<std::string>& parts) {
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i) s += ',';
    s += parts[i];
  }
}
std::string sphere(double x, double y, double z, double d, const Rgba& c) {
  return "{\"pose\":{\"position\":" + vec3(x, y, z) + ",\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}},\"size\":" +
         vec3(d, d, d) + ",\"color\":" + color(c) + "}";
}
std::string text(double x, double y, double z, const std::string& t) {
  std::string s = "{\"pose\":{\"position\":" + vec3(x, y, z) +
                  ",\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}},\"billboard\":true,\"font_size\":14,"
                  "\"scale_invariant\":true,\"color\":" +
                  color({1, 1, 1, 1}) + ",\"text\":";
  append_json_string(s, t);
  return s + "}";
}

std::size_t points_of(const msg::Evaluation& e) { return e.trajectory().size() / kStride; }
std::array<double, 3> at(const msg::Evaluation& e, std::size_t i, std::size_t offset) {
  const auto& t = e.trajectory();
  return {t[i * kStride + offset], t[i * kStride + offset + 1], t[i * kStride + offset + 2]};
}
Rgba error_colour(double err_m) {
  const double u = std::clamp(err_m / kBeadRedAtM, 0.0, 1.0);
  return {u, 1.0 - u, 0.1, 1.0};
}

// A JSON Schema object of number properties (for the Plot panel's channels).
std::string numbers_schema(const std::string& title, const std::vector<const char*>& names) {
  std::string s = "{\"title\":\"" + title + "\",\"type\":\"object\",\"properties\":{";
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) s += ',';
    s += "\"";
    s += names[i];
    s += "\":{\"type\":\"number\"}";
  }
  return s + "}}";
}

// JSON Schemas of the well-known types, for the fields the channels fill.
const char* const kTimeSchema = R"({"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}})";
const char* const kVec3Schema = R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}})";
const char* const kColorSchema =
    R"({"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}})";

std::string pose_schema() {
  return std::string(R"({"type":"object","properties":{"position":)") + kVec3Schema +
         R"(,"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}})";
}
std::string scene_update_schema() {
  const std::string pose = pose_schema();
  const std::string line = R"({"type":"object","properties":{"type":{"type":"integer"},"pose":)" + pose +
                           R"(,"thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},"points":{"type":"array","items":)" +
                           kVec3Schema + R"(},"color":)" + kColorSchema + R"(,"colors":{"type":"array","items":)" + kColorSchema +
                           R"(},"indices":{"type":"array","items":{"type":"integer"}}}})";
  const std::string sphere = R"({"type":"object","properties":{"pose":)" + pose + R"(,"size":)" + kVec3Schema +
                             R"(,"color":)" + kColorSchema + "}}";
  const std::string text = R"({"type":"object","properties":{"pose":)" + pose +
                           R"(,"billboard":{"type":"boolean"},"font_size":{"type":"number"},"scale_invariant":{"type":"boolean"},"color":)" +
                           kColorSchema + R"(,"text":{"type":"string"}}})";
  const std::string entity =
      std::string(R"({"type":"object","properties":{"timestamp":)") + kTimeSchema +
      R"(,"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":)" + kTimeSchema +
      R"(,"frame_locked":{"type":"boolean"},"metadata":{"type":"array","items":{"type":"object","properties":{"key":{"type":"string"},"value":{"type":"string"}}}},"spheres":{"type":"array","items":)" +
      sphere + R"(},"lines":{"type":"array","items":)" + line + R"(},"texts":{"type":"array","items":)" + text + "}}}";
  return std::string(R"({"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array","items":{"type":"object","properties":{"timestamp":)") +
         kTimeSchema + R"(,"type":{"type":"integer"},"id":{"type":"string"}}}},"entities":{"type":"array","items":)" + entity +
         "}}}";
}
std::string poses_schema() {
  return std::string(R"({"title":"foxglove.PosesInFrame","type":"object","properties":{"timestamp":)") + kTimeSchema +
         R"(,"frame_id":{"type":"string"},"poses":{"type":"array","items":)" + pose_schema() + "}}}";
}

}  // namespace

std::vector<FoxgloveChannel> derived_channels(std::uint32_t first_id) {
  return {
      {first_id, kSceneTopic, "json", "foxglove.SceneUpdate", scene_update_schema(), "jsonschema"},
      {first_id + 1, kPosesTopic, "json", "foxglove.PosesInFrame", poses_schema(), "jsonschema"},
      {first_id + 2, kTrainingTopic, "json", "skyforge.Training",
       numbers_schema("skyforge.Training", {"env_steps", "updates", "updates_per_second", "stage", "recent_success",
                                            "recent_return", "recent_error_m", "actors_alive"}),
       "jsonschema"},
      {first_id + 3, kEvaluationSummaryTopic, "json", "skyforge.EvaluationSummary",
       numbers_schema("skyforge.EvaluationSummary", {"env_steps", "stage", "trials", "success_rate", "mean_error_m",
                                                     "mean_return", "crashes", "peak_tilt_deg"}),
       "jsonschema"},
  };
}

std::string scene_update_json(const msg::Evaluation& e, std::uint64_t timestamp_ns) {
  const std::size_t n = points_of(e);
  std::vector<std::string> lines, spheres;
  std::vector<std::array<double, 3>> path;
  for (std::size_t i = 0; i < n; ++i) path.push_back(at(e, i, 1));
  if (!path.empty()) lines.push_back(line(0, path, e.print() ? Rgba{0.4, 0.7, 1.0, 0.5} : Rgba{0.3, 0.6, 1.0, 1.0},
                                          e.print() ? 0.001 : 0.01));
  if (e.print() && e.bead().size() == n) {
    std::vector<std::array<double, 3>> design, bead;
    std::vector<Rgba> bead_colours;
    for (std::size_t i = 1; i < n; ++i) {
      if (e.bead()[i - 1] != 0 && e.bead()[i] != 0) {  // extruding: the design between the two references
        design.push_back(at(e, i - 1, 4));
        design.push_back(at(e, i, 4));
      }
      if (e.bead()[i - 1] == 2 && e.bead()[i] == 2) {  // laid at both ends: a bead segment
        for (std::size_t k : {i - 1, i}) {
          const auto tip = at(e, k, 1), ref = at(e, k, 4);
          bead.push_back(tip);
          bead_colours.push_back(error_colour(std::hypot(tip[0] - ref[0], tip[1] - ref[1], tip[2] - ref[2])));
        }
      }
      if (e.bead()[i] == 1) {
        const auto tip = at(e, i, 1);
        spheres.push_back(sphere(tip[0], tip[1], tip[2], 0.004, {1.0, 0.1, 0.1, 1.0}));
      }
    }
    if (!design.empty()) lines.push_back(line(2, design, {0.6, 0.6, 0.6, 0.6}, 0.002));
    if (!bead.empty()) lines.push_back(line(2, bead, {0.2, 1.0, 0.2, 1.0}, 0.003, &bead_colours));
  } else {
    std::array<double, 3> last{NAN, NAN, NAN};
    for (std::size_t i = 0; i < n; ++i) {  // each distinct target once
      const auto t = at(e, i, 4);
      if (t == last) continue;
      last = t;
      spheres.push_back(sphere(t[0], t[1], t[2], 0.05, {0.1, 1.0, 0.3, 0.8}));
    }
  }
  const std::string label = fmt::format("stage {} {}: success {:.0f}%, error {:.1f} mm @ {} steps", e.stage(), e.stage_name(),
                                        100.0 * e.success_rate(), 1000.0 * e.mean_error(), e.env_steps());
  const auto origin = n ? at(e, 0, 1) : std::array<double, 3>{0, 0, 0};
  std::string s = "{\"deletions\":[],\"entities\":[{\"timestamp\":" + time_json(timestamp_ns) + ",\"frame_id\":\"" + kFrame +
                  "\",\"id\":\"evaluation\",\"lifetime\":{\"sec\":0,\"nsec\":0},\"frame_locked\":false,\"metadata\":["
                  "{\"key\":\"stage\",\"value\":";
  append_json_string(s, e.stage_name());
  s += "},{\"key\":\"kind\",\"value\":\"" + std::string(e.print() ? "print" : "flight") + "\"}],";
  s += "\"arrows\":[],\"cubes\":[],\"spheres\":[";
  join(s, spheres);
  s += "],\"cylinders\":[],\"lines\":[";
  join(s, lines);
  s += "],\"triangles\":[],\"texts\":[" + text(origin[0], origin[1], origin[2] + 0.3, label) + "],\"models\":[]}]}";
  return s;
}

std::string poses_in_frame_json(const msg::Evaluation& e, std::uint64_t timestamp_ns) {
  std::string s = "{\"timestamp\":" + time_json(timestamp_ns) + ",\"frame_id\":\"" + kFrame + "\",\"poses\":[";
  const std::size_t n = points_of(e);
  for (std::size_t i = 0; i < n; ++i) {
    const auto p = at(e, i, 1);
    if (i) s += ',';
    s += "{\"position\":" + vec3(p[0], p[1], p[2]) +
         ",\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}";
  }
  return s + "]}";
}

std::string training_json(const msg::LearnerStats& s) {
  return "{\"env_steps\":" + std::to_string(s.env_steps()) + ",\"updates\":" + std::to_string(s.updates()) +
         ",\"updates_per_second\":" + num(s.updates_per_second()) + ",\"stage\":" + std::to_string(s.stage()) +
         ",\"recent_success\":" + num(s.recent_success()) + ",\"recent_return\":" + num(s.recent_return()) +
         ",\"recent_error_m\":" + num(s.recent_error()) + ",\"actors_alive\":" + std::to_string(s.actors_alive()) + "}";
}

std::string evaluation_summary_json(const msg::Evaluation& e) {
  return "{\"env_steps\":" + std::to_string(e.env_steps()) + ",\"stage\":" + std::to_string(e.stage()) +
         ",\"trials\":" + std::to_string(e.trials()) + ",\"success_rate\":" + num(e.success_rate()) +
         ",\"mean_error_m\":" + num(e.mean_error()) + ",\"mean_return\":" + num(e.mean_return()) +
         ",\"crashes\":" + std::to_string(e.crashes()) + ",\"peak_tilt_deg\":" + num(e.peak_tilt_deg()) + "}";
}

}  // namespace skyforge::monitor
