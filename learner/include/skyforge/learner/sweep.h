// The robustness sweep: a controller judged one axis at a time on plants and conditions around
// the nominal one, target reaching from the fixed start (the test protocol, one waypoint per
// trial). Every point fixes the flown vehicle (sim.plant, each range a single value) at the
// nominal plant except along its axis:
//   attitude_response     the flight stack's attitude time constant 1 / att_p, s
//   motor_time_constant   s
//   command_latency       control periods
//   mass                  true over modelled dry mass
//   thrust_coeff          true over modelled rotor thrust coefficient
//   wind                  steady wind, m/s (random heading), with gusts of 0.35 times it
//                         (a turbulence intensity of 35 %)
//   noise                 measurement noise, times the training stage's (C4's when it has none)
//   initial_yaw           rad
// At every point each controller also flies the hover test: `hover_trials` episodes that start
// at rest on the target and hold it for kHoverTime s (no arrival ends them); the swing of the
// thrust axis's tilt over the last kHoverWindow s (peak to peak of its x and y components, as
// angles, the larger of the two) is what a hover's tilt oscillation is, away from the approach.
// A point is nominal when its value lies inside what the config trains on (the sim.plant range,
// the training stage's wind and noise); the others are extremes. The nominal plant: the
// airframe's attitude gain and motors, no command latency, 10 ms of observation latency, the
// model's coefficients, calm, no noise, yaw 0. Pure: no files (write_sweep), no clock.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "skyforge/config/config.pb.h"
#include "skyforge/learner/evaluation.h"

namespace skyforge::learner {

struct SweepPoint {
  std::string axis;
  std::string unit;
  double value = 0.0;
  bool nominal = true;  // inside the training ranges
};

// Every axis name above, in order.
const std::vector<std::string>& sweep_axes();
// The points of `axes` (all when empty) for the config; throws std::invalid_argument naming an
// unknown axis.
std::vector<SweepPoint> sweep_points(const config::Experiment& cfg, const std::vector<std::string>& axes = {});
// The evaluation config of one point (the run's config with the plant fixed and one evaluation
// stage appended) and the index of that stage.
config::Experiment sweep_config(const config::Experiment& cfg, const SweepPoint& p, int& stage);

inline constexpr double kHoverTime = 6.0, kHoverWindow = 3.0;  // s
inline constexpr int kHoverTrials = 20;

// The hover test's tilt swing, deg: the largest and the median over its trials.
struct HoverSwing {
  double max_deg = 0.0, median_deg = 0.0;
};

struct SweepRow {
  SweepPoint point;
  std::string controller;
  EvalSummary summary;
  HoverSwing hover;
};

// The hover test of one point (a sweep_config and its stage) for one controller, `trials`
// episodes from `seed`.
HoverSwing hover_swing(const config::Experiment& point_cfg, int stage, Controller& controller, int trials,
                       std::uint64_t seed);

// Flies every controller (made fresh per point by the factories, named by their name()) on the
// same `trials` trials from `seed` at every point, and the hover test's `hover_trials`.
using ControllerFactory = std::function<std::unique_ptr<Controller>(const config::Experiment& point_cfg)>;
std::vector<SweepRow> run_sweep(const config::Experiment& cfg, const std::vector<SweepPoint>& points,
                                const std::vector<ControllerFactory>& controllers, int trials, std::uint64_t seed,
                                int hover_trials = kHoverTrials);

// sweep.csv (a row per point and controller), sweep.md (a table per axis) and sweep.json
// (settings and rows) into `dir` (created); throws std::runtime_error naming a file it could not
// write.
void write_sweep(const std::vector<SweepRow>& rows, const std::string& dir, int trials, std::uint64_t seed);
// The markdown tables of sweep.md.
std::string sweep_markdown(const std::vector<SweepRow>& rows);

}  // namespace skyforge::learner
