// The reference a printing nozzle tracks: a time parameterisation of a toolpath (sim/toolpath.h)
// under the envelope's limits. Pure: no clock, no I/O.
//
// The path is cut into runs: maximal stretches of consecutive segments that all extrude or all
// travel (nozzle off). Leading travel before the first extruding segment and trailing travel
// after the last one are dropped (the slicer's homing, purge approach and parking are not part of
// the part); in their place the reference starts with its own approach: a hold of start_hold
// seconds at approach_height above the first extrusion's start and a vertical descent onto it.
// Each run starts and ends at rest. Along a run, the speed is bounded
//   - per segment: extruding segments fly their own speed (the slicer's feed rate, or the
//     override) or print_speed when they have none, brought into [min_print_speed,
//     max_print_speed] (each segment brought in is counted); travel flies min(its speed,
//     travel_speed); a segment's vertical speed is at most climb_speed (the layer change);
//   - at each vertex between two segments by the corner speed of the junction deviation
//     (Grbl's and Marlin's rule: v^2 = a delta sin(theta/2) / (1 - sin(theta/2)), theta the
//     angle between the reversed incoming and the outgoing direction: 0 at a reversal, no bound
//     on a straight line), lowered by the smoothing's reserve below;
//   - by the tangential acceleration max_accel: forward and backward passes over the arc length,
//     0.5 mm apart, give the fastest profile under these bounds (trapezoids);
//   - by the tangential jerk max_jerk: the profile's speed is then averaged over a moving window
//     of tau = 2 max_accel / max_jerk in time, which keeps the speed and acceleration bounds
//     and bounds the jerk by 2 max_accel / tau; a corner's bound is lowered by max_accel tau / 4
//     beforehand, the most the average can raise the speed at a local minimum.
// The position is always on the designed path: the time law is smoothed, not the geometry. A
// corner turns the velocity's direction at once (at the corner speed, as a printer does).
//
// at(t) gives the point, the velocity (speed times the segment's direction), the tangential
// speed and acceleration, whether the nozzle extrudes, the segment and the layer.
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <vector>

#include "skyforge/sim/toolpath.h"

namespace skyforge::sim {

// A reference that cannot be made (no extrusion in the path, a limit that is not positive).
class ReferenceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ReferenceLimits {
  double print_speed = 0.2;        // m/s, extruding segments without a speed
  double min_print_speed = 0.05;   // m/s
  double max_print_speed = 0.3;    // m/s
  double travel_speed = 0.5;       // m/s, the most travel flies
  double climb_speed = 0.1;        // m/s, vertical
  double max_accel = 0.5;          // m/s^2, tangential
  double max_jerk = 5.0;           // m/s^3, tangential
  double junction_deviation = 0.002;  // m
  double time_step = 0.005;        // s, the time grid of the profile
  double arc_step = 0.0005;        // m, the arc-length grid of the passes
  // The approach: the reference first holds still start_hold seconds at approach_height above
  // the first extrusion's start, then descends onto it as travel (a run of its own).
  double approach_height = 0.0;    // m, >= 0 (0: none)
  double start_hold = 0.0;         // s, >= 0
};

struct ReferenceSample {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();      // m
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();      // m/s
  double speed = 0.0;                  // m/s along the path
  double tangential_acceleration = 0.0;  // m/s^2
  double arc_length = 0.0;             // m along the whole reference (travel included)
  double extruded_length = 0.0;        // m of extruding path behind this point
  double extruded_e = 0.0;             // the slicer's E behind this point (its e_per_m over that path)
  double e_per_m = 0.0;                // of the segment here (0 on travel)
  bool extruding = false;              // the point is on an extruding run (the nozzle is on)
  int segment = -1;                    // index into the toolpath's segments (-1: the approach)
  int layer = -1;
};

class Reference {
 public:
  Reference(const Toolpath& path, const ReferenceLimits& limits);

  double duration() const { return duration_; }
  // The reference at time t (clamped to [0, duration()]).
  ReferenceSample at(double t) const;
  // Extruding length (m) of the reference between times t0 and t1 (>= 0 for t1 >= t0).
  double extruded_between(double t0, double t1) const { return at(t1).extruded_length - at(t0).extruded_length; }
  double length() const { return length_; }
  double extrude_length() const { return extrude_length_; }
  double extruded_e() const { return extruded_e_; }  // the slicer's E over the whole reference
  // Extruding segments whose speed was brought into [min_print_speed, max_print_speed].
  int clamped_segments() const { return clamped_; }
  int runs() const { return static_cast<int>(runs_.size()); }
  // The corner speed bound at the vertex between two segments of directions u (in) and w (out),
  // before the reserve (infinity on a straight line).
  static double corner_speed(const Eigen::Vector3d& u, const Eigen::Vector3d& w, double accel, double deviation);
  const ReferenceLimits& limits() const { return limits_; }

 private:
  struct Seg {
    Eigen::Vector3d a, b, dir;
    double s0 = 0.0, length = 0.0;  // start along the run, m
    double e0 = 0.0, e_per_m = 0.0; // E before the segment along the run, and per metre of it
    double speed_limit = 0.0;
    int index = -1, layer = -1;
  };
  struct Run {
    std::vector<Seg> segs;
    double length = 0.0;
    bool extruding = false;
    double t0 = 0.0, s_offset = 0.0, extruded_offset = 0.0, e_offset = 0.0, e = 0.0;
    std::vector<double> s, v, a;  // on the time grid from t0, step limits_.time_step
  };
  void plan(Run& run) const;

  ReferenceLimits limits_;
  std::vector<Run> runs_;
  double duration_ = 0.0, length_ = 0.0, extrude_length_ = 0.0, extruded_e_ = 0.0;
  double hold_ = 0.0;  // start_hold
  int clamped_ = 0;
};

}  // namespace skyforge::sim
