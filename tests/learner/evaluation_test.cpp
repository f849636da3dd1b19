// The evaluator: metric computations against hand-computed cases, the condition sets it builds,
// determinism for a seed (same trials, same numbers, for every controller), and the PID
// baseline's known behaviour under the protocol.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "skyforge/common/config.h"
#include "skyforge/learner/evaluation.h"

#include "../sim/test_util.h"

namespace skyforge::learner {
namespace {

TrialResult trial(sim::EpisodeEnd end, double ret, double err, std::vector<double> wp_times, std::size_t wps) {
  TrialResult t;
  t.end = end;
  t.episode_return = ret;
  t.final_error = err;
  t.waypoint_times = std::move(wp_times);
  t.waypoints_reached = t.waypoint_times.size();
  t.waypoints = wps;
  t.effort = 2.0;
  t.time = 3.0;
  return t;
}

TEST(EvalMetrics, MatchHandComputedValues) {
  const std::vector<TrialResult> trials = {
      trial(sim::EpisodeEnd::kSuccess, 100, 0.05, {1.0, 3.0}, 2),
      trial(sim::EpisodeEnd::kCrash, -50, 2.0, {2.0}, 2),
      trial(sim::EpisodeEnd::kTimeLimit, 10, 0.5, {}, 2),
      trial(sim::EpisodeEnd::kSuccess, 80, 0.05, {4.0, 5.0}, 2),
  };
  const EvalSummary s = summarize(trials);
  EXPECT_EQ(s.trials, 4);
  EXPECT_DOUBLE_EQ(s.mean_return, 35.0);
  // population std of {100, -50, 10, 80}: deviations 65, -85, -25, 45 -> (4225+7225+625+2025)/4
  EXPECT_NEAR(s.std_return, std::sqrt(14100.0 / 4), 1e-12);
  EXPECT_NEAR(s.mean_error, 0.65, 1e-12);
  // deviations -0.6, 1.35, -0.15, -0.6 -> (0.36 + 1.8225 + 0.0225 + 0.36) / 4
  EXPECT_NEAR(s.precision, std::sqrt(2.565 / 4), 1e-12);
  EXPECT_DOUBLE_EQ(s.success_rate, 0.5);
  EXPECT_EQ(s.crashes, 1);
  EXPECT_EQ(s.time_limits, 1);
  // Waypoint legs: 1, 2 | 2 | - | 4, 1 -> mean 2; first waypoints 1, 2, 4 -> 7/3.
  EXPECT_DOUBLE_EQ(s.mean_waypoint_time, 2.0);
  EXPECT_NEAR(s.mean_first_waypoint_time, 7.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(s.waypoint_completion, 5.0 / 8);
  EXPECT_DOUBLE_EQ(s.mean_effort, 2.0);
  EXPECT_EQ(summarize({}).trials, 0);
}

TEST(EvalMetrics, FlightMetricsMatchHandComputedValues) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  auto t = [](sim::EpisodeEnd end, double err, double crossing, double tilt_deg, double speed, int steps, int sat,
              std::vector<double> settled) {
    TrialResult r = trial(end, 0, err, {}, 1);
    r.crossing_error = crossing;
    r.peak_tilt = tilt_deg * std::numbers::pi / 180.0;
    r.peak_speed = speed;
    r.steps = steps;
    r.saturated_steps = sat;
    r.settled_errors = std::move(settled);
    return r;
  };
  const std::vector<TrialResult> trials = {
      t(sim::EpisodeEnd::kSuccess, 0.02, 0.04, 30, 1.5, 100, 10, {0.03, 0.02}),
      t(sim::EpisodeEnd::kCrash, 2.0, 2.0, 35, 4.0, 50, 50, {}),
      t(sim::EpisodeEnd::kSuccess, 0.01, 0.09, 10, 0.5, 250, 0, {0.01}),
      t(sim::EpisodeEnd::kTimeLimit, 0.5, 0.5, 20, 2.5, 100, 40, {0.05}),
  };
  const EvalSummary s = summarize(trials);
  EXPECT_NEAR(s.peak_tilt_deg, 35.0, 1e-12);
  EXPECT_NEAR(s.median_peak_tilt_deg, 25.0, 1e-12);  // (20 + 30) / 2
  EXPECT_DOUBLE_EQ(s.peak_speed_mps, 4.0);
  EXPECT_DOUBLE_EQ(s.median_peak_speed_mps, 2.0);     // (1.5 + 2.5) / 2
  EXPECT_DOUBLE_EQ(s.saturated_fraction, 100.0 / 500.0);  // of all steps, not a mean of ratios
  // The settled error (mean_error) and the crossing error are different means.
  EXPECT_NEAR(s.mean_error, (0.02 + 2.0 + 0.01 + 0.5) / 4, 1e-12);
  EXPECT_NEAR(s.crossing_error, (0.04 + 2.0 + 0.09 + 0.5) / 4, 1e-12);
  // precision: deviations -0.6125, 1.3675, -0.6225, -0.1325 from 0.6325.
  EXPECT_NEAR(s.precision, std::sqrt((0.37515625 + 1.87005625 + 0.38750625 + 0.01755625) / 4), 1e-12);
  EXPECT_NEAR(s.mean_waypoint_error, (0.03 + 0.02 + 0.01 + 0.05) / 4, 1e-12);  // over every reached waypoint
  EXPECT_EQ(s.successes, 2);
  // An odd number of trials: the median is the middle one.
  const EvalSummary three = summarize(std::span<const TrialResult>(trials).first(3));
  EXPECT_NEAR(three.median_peak_tilt_deg, 30.0, 1e-12);
  EXPECT_DOUBLE_EQ(three.median_peak_speed_mps, 1.5);
  EXPECT_DOUBLE_EQ(three.saturated_fraction, 60.0 / 400.0);
  EXPECT_NEAR(30 * kDeg, trials[0].peak_tilt, 1e-15);
}

// Flies the same normalised action every step.
class Constant final : public Controller {
 public:
  Constant(std::array<float, 3> a, std::string name) : a_(a), name_(std::move(name)) {}
  std::string name() const override { return name_; }
  void reset(std::size_t) override {}
  void act(std::span<const float>, std::size_t n, std::span<const std::size_t>, std::span<float> actions) override {
    for (std::size_t i = 0; i < n; ++i) std::copy(a_.begin(), a_.end(), actions.begin() + static_cast<std::ptrdiff_t>(i * 3));
  }

 private:
  std::array<float, 3> a_;
  std::string name_;
};

TEST(Evaluation, MeasuresPeakTiltSpeedAndSaturationOfTheFlight) {
  // Skyforge arm: tilt disc of 35 deg, 3.5 N, on its earlier mechanics (guidance model, attitude
  // actions: the flight is what the actions say); without the speed governor, so that the
  // commands below are flown as given (the governor's own check is at the end).
  const auto governed = resolve_experiment("", "t", {sim::testing::legacy_mechanics()});
  auto cfg = governed;
  cfg.mutable_env()->set_speed_governor_rate(0);
  const sim::EnvModel model(cfg);
  const double limit_deg = cfg.env().max_tilt_command() * 180.0 / std::numbers::pi;
  EvalSpec spec;
  spec.trials = 3;
  spec.keep_trajectories = 3;
  auto thrust = [&](double newtons) {
    sim::AttitudeCommand c;
    c.thrust = newtons;
    return model.unscale_action(c)[2];
  };
  // Hovering: level, at rest, nothing at a bound, until the time limit.
  Constant hover({0, 0, thrust(0.1 * 9.81)}, "hover");
  const EvalReport h = run_evaluation(cfg, hover, spec);
  EXPECT_LT(h.summary.peak_tilt_deg, 1e-9);
  EXPECT_LT(h.summary.peak_speed_mps, 1e-5);
  EXPECT_EQ(h.summary.saturated_fraction, 0.0);
  EXPECT_EQ(h.summary.time_limits, 3);
  const int limit_steps = static_cast<int>(std::lround(cfg.env().task().time_limit_per_waypoint() / model.dt()));
  for (const auto& t : h.trials) EXPECT_EQ(t.steps, limit_steps);  // the time limit of one waypoint
  // Full thrust: saturated every step (thrust at its bound), still level.
  Constant climb({0, 0, 1}, "climb");
  const EvalReport c = run_evaluation(cfg, climb, spec);
  EXPECT_DOUBLE_EQ(c.summary.saturated_fraction, 1.0);
  EXPECT_LT(c.summary.peak_tilt_deg, 1e-9);
  // A saturated corner of the roll/pitch square: the disc's edge (saturated), tilted
  // acos(cos^2(35 deg / sqrt 2)) = 34.43 deg, flying away faster and faster.
  Constant corner({1, 1, thrust(0.1 * 9.81 / std::cos(34.43 * std::numbers::pi / 180.0))}, "corner");
  const EvalReport k = run_evaluation(cfg, corner, spec);
  EXPECT_DOUBLE_EQ(k.summary.saturated_fraction, 1.0);
  const double corner_deg = std::acos(std::pow(std::cos(cfg.env().max_tilt_command() / std::sqrt(2.0)), 2)) * 180.0 / std::numbers::pi;
  EXPECT_NEAR(k.summary.peak_tilt_deg, corner_deg, 1e-3);
  EXPECT_LE(k.summary.peak_tilt_deg, limit_deg + 1e-9);
  // The peaks are those of the flown trajectories (tilt of the thrust axis, speed).
  for (std::size_t i = 0; i < k.trajectories.size(); ++i) {
    double tilt = 0, speed = 0;
    for (const auto& p : k.trajectories[i]) {
      tilt = std::max(tilt, std::acos(std::cos(p.euler[0]) * std::cos(p.euler[1])));
      speed = std::max(speed, p.velocity.norm());
    }
    EXPECT_NEAR(k.trials[i].peak_tilt, tilt, 1e-9);
    EXPECT_DOUBLE_EQ(k.trials[i].peak_speed, speed);
    EXPECT_EQ(k.trials[i].steps, static_cast<int>(k.trajectories[i].size()));
    EXPECT_GT(speed, 2.0);
  }
  // With the arm's speed governor the same command never flies faster than the 2 m/s cruise speed.
  const EvalReport g = run_evaluation(governed, corner, spec);
  EXPECT_GT(k.summary.peak_speed_mps, 3.0);
  EXPECT_LE(g.summary.peak_speed_mps, governed.env().cruise_speed() + 1e-3);
  EXPECT_GT(g.summary.peak_speed_mps, governed.env().cruise_speed() - 0.05);
}

// A strict JSON reader (RFC 8259): enough to tell whether summary.json is valid and to look
// values up. Throws std::runtime_error with the offset of the first problem.
struct Json {
  enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = kNull;
  bool boolean = false;
  double number = 0;
  std::string string;
  std::vector<Json> array;
  std::vector<std::pair<std::string, Json>> object;
  bool has(const std::string& key) const {
    for (const auto& kv : object)
      if (kv.first == key) return true;
    return false;
  }
  // The value of `key` (std::out_of_range when there is none).
  const Json& at(const std::string& key) const {
    for (const auto& kv : object)
      if (kv.first == key) return kv.second;
    throw std::out_of_range("no key " + key);
  }
};

class JsonReader {
 public:
  explicit JsonReader(std::string_view text) : s_(text) {}
  Json read() {
    Json v = value();
    skip_ws();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw std::runtime_error("invalid JSON at offset " + std::to_string(i_) + ": " + why);
  }
  void skip_ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\r' || s_[i_] == '\t')) ++i_;
  }
  char peek() {
    skip_ws();
    if (i_ >= s_.size()) fail("unexpected end");
    return s_[i_];
  }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  void literal(std::string_view word) {
    if (s_.substr(i_, word.size()) != word) fail("bad literal");
    i_ += word.size();
  }
  Json value() {
    Json v;
    switch (peek()) {
      case '{': {
        v.kind = Json::kObject;
        ++i_;
        if (peek() == '}') {
          ++i_;
          return v;
        }
        while (true) {
          if (peek() != '"') fail("object key must be a string");
          std::string key = string_literal();
          if (v.has(key)) fail("duplicate key " + key);
          expect(':');
          v.object.emplace_back(key, value());
          if (peek() == ',') {
            ++i_;
            continue;
          }
          expect('}');
          return v;
        }
      }
      case '[': {
        v.kind = Json::kArray;
        ++i_;
        if (peek() == ']') {
          ++i_;
          return v;
        }
        while (true) {
          v.array.push_back(value());
          if (peek() == ',') {
            ++i_;
            continue;
          }
          expect(']');
          return v;
        }
      }
      case '"':
        v.kind = Json::kString;
        v.string = string_literal();
        return v;
      case 't':
        literal("true");
        v.kind = Json::kBool;
        v.boolean = true;
        return v;
      case 'f':
        literal("false");
        v.kind = Json::kBool;
        return v;
      case 'n':
        literal("null");
        return v;
      default:
        v.kind = Json::kNumber;
        v.number = number();
        return v;
    }
  }
  std::string string_literal() {
    expect('"');
    std::string out;
    while (true) {
      if (i_ >= s_.size()) fail("unterminated string");
      const char c = s_[i_++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) fail("raw control character in a string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i_ >= s_.size()) fail("unterminated escape");
      const char e = s_[i_++];
      switch (e) {
        case '"': case '\\': case '/': out += e; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          if (i_ + 4 > s_.size()) fail("short \\u escape");
          unsigned code = 0;
          for (int k = 0; k < 4; ++k) {
            const char h = s_[i_++];
            if (!std::isxdigit(static_cast<unsigned char>(h))) fail("bad \\u escape");
            code = code * 16 + static_cast<unsigned>(std::isdigit(static_cast<unsigned char>(h)) ? h - '0' : (std::tolower(h) - 'a' + 10));
          }
          if (code >= 0x80) fail("non-ASCII \\u escape (not needed here)");
          out += static_cast<char>(code);
          break;
        }
        default: fail("bad escape");
      }
    }
  }
  double number() {
    const std::size_t start = i_;
    auto digits = [&] {
      const std::size_t from = i_;
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
      if (i_ == from) fail("digit expected");
    };
    if (i_ < s_.size() && s_[i_] == '-') ++i_;
    if (i_ < s_.size() && s_[i_] == '0') {
      ++i_;
    } else {
      digits();
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      digits();
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      digits();
    }
    return std::stod(std::string(s_.substr(start, i_ - start)));
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

TEST(JsonReaderSelfTest, AcceptsJsonAndRejectsTheRest) {
  const Json j = JsonReader(R"({"a": [1, -2.5e3, true, null], "b": {"c": "x\"y\u0041"}})").read();
  ASSERT_EQ(j.kind, Json::kObject);
  EXPECT_EQ(j.at("a").array.size(), 4u);
  EXPECT_EQ(j.at("a").array[1].number, -2500);
  EXPECT_EQ(j.at("b").at("c").string, "x\"yA");
  for (const char* bad : {"{\"a\": 1,}", "{\"a\": 1 \"b\": 2}", "[1, 2", "{\"a\": nan}", "{\"a\": 01}", "{\"a\": 1}}",
                          "{\"a\": 1, \"a\": 2}", "{\"a\": \"tab\there\"}", "{a: 1}", "{\"a\": .5}"})
    EXPECT_THROW(JsonReader(bad).read(), std::runtime_error) << bad;
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(Evaluation, SummaryJsonIsValidAndCarriesTheBaselines) {
  const auto cfg = default_experiment();
  EvalSpec spec;
  spec.trials = 4;
  spec.keep_trajectories = 1;
  // A name that needs escaping in JSON.
  Constant policy({0.1f, -0.1f, 0.0f}, "policy \"v2\" \\ tab\t");
  PidBaseline nominal(cfg, cfg.pid(), 4), payload(cfg, cfg.pid_payload(), 4);
  const EvalReport r = run_evaluation(cfg, policy, spec);
  const std::vector<EvalReport> baselines = {run_evaluation(cfg, nominal, spec), run_evaluation(cfg, payload, spec)};
  const auto dir = std::filesystem::temp_directory_path() / ("skyforge_eval_json_" + std::to_string(::getpid()));
  write_report(r, (dir / "with").string(), baselines);
  write_report(r, (dir / "without").string());

  const Json with = JsonReader(read_text(dir / "with" / "summary.json")).read();
  ASSERT_EQ(with.kind, Json::kObject);
  EXPECT_EQ(with.at("controller").string, "policy \"v2\" \\ tab\t");
  for (const char* key : {"success_rate", "mean_error", "crossing_error", "peak_tilt_deg", "peak_speed_mps",
                          "saturated_fraction", "median_peak_tilt_deg", "mean_return"}) {
    ASSERT_TRUE(with.has(key)) << key;
    EXPECT_EQ(with.at(key).kind, Json::kNumber) << key;
  }
  EXPECT_NEAR(with.at("peak_tilt_deg").number, r.summary.peak_tilt_deg, 1e-6 * (1 + r.summary.peak_tilt_deg));
  ASSERT_TRUE(with.has("baselines"));
  const Json* b = &with.at("baselines");
  ASSERT_EQ(b->kind, Json::kArray);
  ASSERT_EQ(b->array.size(), 2u);
  EXPECT_EQ(b->array[0].at("controller").string, "PID nominal");
  EXPECT_EQ(b->array[1].at("controller").string, "PID payload-tuned");
  for (const Json& e : b->array) {
    ASSERT_EQ(e.kind, Json::kObject);
    EXPECT_EQ(e.at("trials").number, 4);
    EXPECT_FALSE(e.has("baselines"));  // not nested
    EXPECT_EQ(e.at("peak_speed_mps").kind, Json::kNumber);
  }
  EXPECT_NEAR(b->array[1].at("success_rate").number, baselines[1].summary.success_rate, 1e-9);

  const Json without = JsonReader(read_text(dir / "without" / "summary.json")).read();
  ASSERT_EQ(without.kind, Json::kObject);
  EXPECT_FALSE(without.has("baselines"));
  EXPECT_EQ(without.object.size() + 1, with.object.size());
  // summary.md: the header (two lines) and a row per controller.
  std::istringstream md(read_text(dir / "with" / "summary.md"));
  std::string line;
  int rows = 0;
  while (std::getline(md, line)) rows += !line.empty();
  EXPECT_EQ(rows, 2 + 3);
  std::filesystem::remove_all(dir);
}

TEST(Evaluation, SummaryJsonWritesNonFiniteMetricsAsNullAndEscapesControlCharacters) {
  EvalReport r;
  r.controller = std::string("bell\x07 nul", 9) + "\n";
  r.stage_name = "C1";
  r.spec.seed = 900;
  r.summary.trials = 2;
  r.summary.mean_error = std::nan("");
  r.summary.mean_return = std::numeric_limits<double>::infinity();
  r.summary.std_return = -std::numeric_limits<double>::infinity();
  r.summary.success_rate = 0.5;
  const Json j = JsonReader(summary_json(r)).read();
  EXPECT_EQ(j.at("controller").string, r.controller);
  for (const char* key : {"mean_error", "mean_return", "std_return"}) EXPECT_EQ(j.at(key).kind, Json::kNull) << key;
  EXPECT_EQ(j.at("success_rate").number, 0.5);
  EXPECT_EQ(j.at("crashes").kind, Json::kNumber);  // zeros and false are printed too
  EXPECT_EQ(j.at("noise").kind, Json::kBool);
  EXPECT_EQ(j.at("seed").number, 900);
  EXPECT_FALSE(j.has("baselines"));
  // A seed a JSON number (a double) cannot hold exactly is written as its digits.
  r.spec.seed = 18446744073709551615u;
  EXPECT_EQ(JsonReader(summary_json(r)).read().at("seed").string, "18446744073709551615");
}

TEST(EvalConditions, TakeEachConditionFromTheCurriculum) {
  const auto cfg = default_experiment();
  EvalSpec spec;
  spec.waypoints = 6;
  spec.conditions = {true, true, true};
  int stage = -1;
  const auto e = evaluation_config(cfg, spec, stage);
  ASSERT_EQ(stage, cfg.curriculum().stage_size());
  const auto& st = e.curriculum().stage(stage);
  EXPECT_EQ(st.min_waypoints(), 6u);
  EXPECT_EQ(st.max_waypoints(), 6u);
  EXPECT_FALSE(st.random_start());
  EXPECT_GT(st.noise_position(), 0.0);
  EXPECT_GT(st.payload().hi(), 0.0);
  EXPECT_GT(st.wind().gust_std(), 0.0);
  EXPECT_EQ(st.name(), "EVAL_multi6_noise_mass_wind");

  spec = {};
  const auto s1 = evaluation_config(cfg, spec, stage).curriculum().stage(stage);
  EXPECT_EQ(s1.noise_position(), 0.0);
  EXPECT_FALSE(s1.has_payload());
  EXPECT_FALSE(s1.has_wind());

  // The Skyforge arm deposits along the print path from the first waypoint on (C3, C4): the
  // variable-mass condition flies the same deposition, not one from take-off.
  EXPECT_TRUE(st.extrude_from_first_waypoint());
  EXPECT_EQ(st.extrude_probability(), cfg.curriculum().stage(2).extrude_probability());
  const auto paper = resolve_experiment("arm: PAPER", "t");
  int paper_stage = -1;
  spec.conditions = {false, true, false};
  const auto pe = evaluation_config(paper, spec, paper_stage);
  EXPECT_FALSE(pe.curriculum().stage(paper_stage).extrude_from_first_waypoint());
  EXPECT_GT(pe.curriculum().stage(paper_stage).extrude_start().hi(), 0.0);  // the paper's timed start
  spec = {};

  // A curriculum without noise cannot evaluate "noise on": a clear error, not a silent no-op.
  auto calm = resolve_experiment("curriculum { stage { name: \"only\" } }", "test");
  spec.conditions.noise = true;
  EXPECT_THROW(evaluation_config(calm, spec, stage), std::invalid_argument);
}

TEST(Evaluation, DeterministicForASeedAndPairedAcrossControllers) {
  const auto cfg = default_experiment();
  EvalSpec spec;
  spec.trials = 12;
  spec.waypoints = 3;
  spec.conditions.noise = true;
  spec.conditions.variable_mass = true;
  PidBaseline a(cfg, cfg.pid(), 12), b(cfg, cfg.pid(), 12);
  const EvalReport r1 = run_evaluation(cfg, a, spec);
  const EvalReport r2 = run_evaluation(cfg, b, spec);
  ASSERT_EQ(r1.trials.size(), 12u);
  for (std::size_t i = 0; i < r1.trials.size(); ++i) {
    EXPECT_EQ(r1.trials[i].episode_return, r2.trials[i].episode_return);
    EXPECT_EQ(r1.trials[i].final_position, r2.trials[i].final_position);
    EXPECT_EQ(r1.trials[i].waypoints, 3u);
    EXPECT_GE(r1.trials[i].mass_start, r1.trials[i].mass_end);
  }
  ASSERT_EQ(r1.trajectories.size(), 3u);
  EXPECT_FALSE(r1.trajectories[0].empty());
  // Another seed flies other trials.
  spec.seed = 901;
  const EvalReport r3 = run_evaluation(cfg, a, spec);
  EXPECT_NE(r1.trials[0].target, r3.trials[0].target);
}

TEST(Evaluation, VariableMassTrialsDepositFromTheFirstWaypoint) {
  // Skyforge arm (at dt 0.01 s, where the PID is tuned), three waypoints, 0-50 g: no material
  // leaves before the first waypoint is reached; after it, the mass goes down.
  const auto cfg = resolve_experiment("sim { dt: 0.01 substeps: 10 }", "t", {sim::testing::legacy_mechanics()});
  EvalSpec spec;
  spec.trials = 3;
  spec.waypoints = 3;
  spec.conditions.variable_mass = true;
  spec.keep_trajectories = 3;
  PidBaseline pid(cfg, cfg.pid_payload(), 3);
  const EvalReport r = run_evaluation(cfg, pid, spec);
  int checked = 0;
  for (std::size_t i = 0; i < r.trajectories.size(); ++i) {
    const auto& tr = r.trajectories[i];
    ASSERT_FALSE(tr.empty());
    const double m0 = r.trials[i].mass_start;
    if (m0 <= 0.1 + 1e-4 || r.trials[i].waypoints_reached == 0) continue;  // nothing to deposit, or never there
    for (const auto& p : tr) {
      if (p.waypoint_index == 0) {
        ASSERT_EQ(p.mass, m0) << "trial " << i << " lost mass at t = " << p.t;
      }
    }
    EXPECT_LT(r.trials[i].mass_end, m0) << "trial " << i;
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST(Evaluation, PidReachesTheTargetAtNominalMassAndWritesTheReport) {
  const auto cfg = resolve_experiment("", "t", {sim::testing::kNominalPlant});
  EvalSpec spec;
  spec.trials = 20;
  PidBaseline pid(cfg, cfg.pid(), 20);
  const EvalReport r = run_evaluation(cfg, pid, spec);
  EXPECT_EQ(r.summary.success_rate, 1.0);  // docs/SIMULATOR.md: PID 100 % at the nominal mass
  EXPECT_LT(r.summary.mean_error, 0.1);
  const auto dir = std::filesystem::temp_directory_path() / ("skyforge_eval_test_" + std::to_string(::getpid()));
  write_report(r, dir.string());
  for (const char* f : {"summary.json", "summary.md", "trials.csv", "trajectory_0.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  std::ifstream t(dir / "trials.csv");
  std::string line;
  int rows = -1;
  while (std::getline(t, line)) ++rows;
  EXPECT_EQ(rows, 20);
  std::filesystem::remove_all(dir);
}

TEST(Evaluation, RewardSurfacePeaksAtTheTarget) {
  const auto cfg = default_experiment();
  const auto rows = reward_surface(cfg, 0, 1.0, 0.5);
  ASSERT_EQ(rows.size(), 25u);
  double best = -1e9, bx = 9, by = 9;
  for (const auto& r : rows)
    if (r[2] > best) {
      best = r[2];
      bx = r[0];
      by = r[1];
    }
  EXPECT_EQ(bx, 0.0);
  EXPECT_EQ(by, 0.0);
  EXPECT_THROW(reward_surface(cfg, 9, 1.0, 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace skyforge::learner
