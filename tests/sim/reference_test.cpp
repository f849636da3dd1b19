// The print reference (sim/reference.h): sampled every millisecond, it stays on the designed
// path, starts and ends each run at rest, respects the speed, corner, acceleration and jerk
// bounds, covers the whole path once, and carries the slicer's E along it.
#include "skyforge/sim/reference.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "skyforge/sim/print.h"

namespace skyforge::sim {
namespace {

using Eigen::Vector3d;

// Two layers of a 0.4 m square loop at 5 mm, a travel between them (with a climb), a 0.1 m
// extrusion at 1 m/s (above the envelope: brought in) and a shallow 20-degree kink; metres at
// scale 1000 (the numbers are metres, F metres per minute: F12 is 0.2 m/s).
const char* kPath = R"(G21
G90
M82
G1 X0 Y0 Z0.005 F3000
G1 X0.4 Y0 E1 F12
G1 X0.4 Y0.4 E2
G1 X0 Y0.4 E3
G1 X0 Y0 E4
G1 Z0.010 F600
G1 X0.05 Y0.05 F6000
G1 X0.45 Y0.05 E5 F12
G1 X0.55 Y0.05 E5.25 F60
G1 X0.65 Y0.0864 E5.5 F12
)";

Toolpath path() {
  ToolpathOptions o;
  o.scale = 1000.0;
  return parse_gcode_text(kPath, o, "square.gcode");
}

double distance_to_path(const Toolpath& p, const Vector3d& x) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& s : p.segments) d = std::min(d, point_segment_distance(x, s.start, s.end));
  return d;
}

TEST(Reference, StaysOnThePathWithinEveryLimit) {
  const Toolpath p = path();
  ReferenceLimits l;  // 0.05-0.3 m/s, 0.5 m/s^2, 5 m/s^3, 2 mm junction deviation, travel 0.5, climb 0.1
  const Reference r(p, l);
  EXPECT_EQ(r.runs(), 3);  // extrude, travel (climb and move), extrude
  EXPECT_EQ(r.clamped_segments(), 1);  // the 1 m/s segment
  double expected_extrude = 0.0;
  for (const auto& s : p.segments)
    if (s.extruding) expected_extrude += s.length();
  EXPECT_NEAR(r.extrude_length(), expected_extrude, 1e-9);
  EXPECT_GT(r.duration(), r.length() / 0.3);

  double max_print = 0.0, max_travel = 0.0, prev_arc = 0.0, prev_e = 0.0;
  for (double t = 0.0; t <= r.duration() + 1e-12; t += 0.001) {
    const ReferenceSample s = r.at(t);
    ASSERT_LT(distance_to_path(p, s.position), 1e-9) << "off the path at t " << t;
    EXPECT_GE(s.speed, -1e-12);
    EXPECT_NEAR(s.velocity.norm(), std::fabs(s.speed), 1e-12);
    double& top = s.extruding ? max_print : max_travel;
    top = std::max(top, s.speed);
    EXPECT_GE(s.arc_length, prev_arc - 1e-12) << "the reference went back";
    EXPECT_GE(s.extruded_e, prev_e - 1e-12);
    prev_arc = s.arc_length;
    prev_e = s.extruded_e;
    if (s.segment >= 0) {
      const auto& sg = p.segments[static_cast<std::size_t>(s.segment)];
      if (std::fabs(sg.start.z() - sg.end.z()) > 0) {
        EXPECT_LE(std::fabs(s.velocity.z()), l.climb_speed + 1e-9);
      }
    }
  }
  // Acceleration and jerk as finite differences on the profile's own time grid.
  const double h = l.time_step;
  double prev_speed = 0.0, prev_acc = 0.0, max_jerk = 0.0, max_acc = 0.0;
  for (int k = 0; k * h <= r.duration() + 1e-12; ++k) {
    const double speed = r.at(k * h).speed;
    if (k > 0) {
      const double acc = (speed - prev_speed) / h;
      max_acc = std::max(max_acc, std::fabs(acc));
      if (k > 1) max_jerk = std::max(max_jerk, std::fabs(acc - prev_acc) / h);
      prev_acc = acc;
    }
    prev_speed = speed;
  }
  EXPECT_LE(max_print, l.max_print_speed + 1e-9);
  EXPECT_GT(max_print, 0.95 * 0.2);  // F12 = 0.2 m/s is reached on the long sides
  EXPECT_LE(max_travel, l.travel_speed + 1e-9);
  EXPECT_LE(max_acc, l.max_accel * 1.01);
  EXPECT_LE(max_jerk, l.max_jerk * 1.01);
  EXPECT_GT(max_acc, 0.9 * l.max_accel);  // and they are used, not just respected
  const ReferenceSample end = r.at(r.duration());
  EXPECT_NEAR(end.arc_length, r.length(), 1e-9);
  EXPECT_NEAR(end.extruded_e, 5.5, 1e-9);
  EXPECT_NEAR(end.speed, 0.0, 1e-12);
  EXPECT_NEAR(r.at(0).speed, 0.0, 1e-12);
}

TEST(Reference, SlowsForCornersBySharpness) {
  const Toolpath p = path();
  ReferenceLimits l;
  const Reference r(p, l);
  // The speed where the reference passes each square corner (0.4, 0), (0.4, 0.4), (0, 0.4) and the
  // 20-degree kink at (0.55, 0.05), against the junction-deviation bound.
  const double square = Reference::corner_speed(Vector3d(1, 0, 0), Vector3d(0, 1, 0), l.max_accel, l.junction_deviation);
  EXPECT_NEAR(square, std::sqrt(0.5 * 0.002 * std::sqrt(0.5) / (1 - std::sqrt(0.5))), 1e-12);
  EXPECT_TRUE(std::isinf(Reference::corner_speed(Vector3d(1, 0, 0), Vector3d(1, 0, 0), 0.5, 0.002)));
  EXPECT_NEAR(Reference::corner_speed(Vector3d(1, 0, 0), Vector3d(-1, 0, 0), 0.5, 0.002), 0.0, 1e-12);
  const Vector3d dir_in(1, 0, 0), dir_out = Vector3d(0.1, 0.0364, 0).normalized();
  const double kink = Reference::corner_speed(dir_in, dir_out, l.max_accel, l.junction_deviation);
  EXPECT_GT(kink, square);
  struct Corner {
    Vector3d at;
    double bound;
  };
  const Corner corners[] = {{{0.4, 0, 0.005}, square}, {{0.4, 0.4, 0.005}, square}, {{0, 0.4, 0.005}, square},
                            {{0.55, 0.05, 0.010}, std::min(kink, 0.3)}};
  for (const auto& c : corners) {
    double best = 1e9, speed_there = 0.0;
    for (double t = 0.0; t <= r.duration(); t += 0.0005) {
      const ReferenceSample s = r.at(t);
      const double d = (s.position - c.at).norm();
      if (d < best) best = d, speed_there = s.speed;
    }
    EXPECT_LT(best, 1e-3) << "the reference never passed " << c.at.transpose();
    EXPECT_LE(speed_there, c.bound + 1e-3) << "at " << c.at.transpose();
  }
  // On a long straight side it is not slowed: the middle of the first side at the print speed.
  double mid_speed = 0.0;
  for (double t = 0.0; t <= r.duration(); t += 0.0005) {
    const ReferenceSample s = r.at(t);
    if ((s.position - Vector3d(0.2, 0, 0.005)).norm() < 2e-4) mid_speed = s.speed;
  }
  EXPECT_NEAR(mid_speed, 0.2, 1e-6);
}

TEST(Reference, ApproachHoldsThenDescends) {
  const Toolpath p = path();
  ReferenceLimits l;
  l.approach_height = 0.3;
  l.start_hold = 2.0;
  const Reference r(p, l);
  EXPECT_EQ(r.runs(), 4);
  for (double t : {0.0, 1.0, 1.999}) {
    const ReferenceSample s = r.at(t);
    EXPECT_NEAR((s.position - Vector3d(0, 0, 0.305)).norm(), 0.0, 1e-12) << t;
    EXPECT_EQ(s.speed, 0.0);
    EXPECT_FALSE(s.extruding);
    EXPECT_EQ(s.segment, -1);
  }
  // Descending at most at the climb speed, then extruding from (0, 0, 0.005).
  bool extruded = false;
  for (double t = 2.0; t < r.duration() && !extruded; t += 0.001) {
    const ReferenceSample s = r.at(t);
    if (s.extruding) {
      extruded = true;
      EXPECT_NEAR((s.position - Vector3d(0, 0, 0.005)).norm(), 0.0, 1e-3);
    } else {
      EXPECT_LE(std::fabs(s.velocity.z()), l.climb_speed + 1e-9);
      EXPECT_NEAR(s.position.x(), 0.0, 1e-12);
    }
  }
  EXPECT_TRUE(extruded);
  EXPECT_GT(r.at(2.0 + 0.3 / l.climb_speed).position.z(), 0.005 - 1e-12);
}

TEST(Reference, RejectsWhatCannotBeFlown) {
  ToolpathOptions o;
  o.scale = 1000.0;
  const Toolpath travel_only = parse_gcode_text("G1 X1 Y0 F600\nG1 X1 Y1\n", o, "t.gcode");
  EXPECT_THROW(Reference(travel_only, ReferenceLimits{}), ReferenceError);
  ReferenceLimits bad;
  bad.max_jerk = 0;
  EXPECT_THROW(Reference(path(), bad), ReferenceError);
  bad = {};
  bad.min_print_speed = 0.4;
  EXPECT_THROW(Reference(path(), bad), ReferenceError);
}

}  // namespace
}  // namespace skyforge::sim
