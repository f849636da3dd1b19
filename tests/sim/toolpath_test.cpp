// Toolpaths from G-code and CSV (sim/toolpath.h): hand-written snippets against hand values.
// Most tests read at scale 1000, where a toolpath's metres are the G-code's millimetre numbers.
#include "skyforge/sim/toolpath.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

namespace skyforge::sim {
namespace {

using Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

ToolpathOptions mm() {
  ToolpathOptions o;
  o.scale = 1000.0;  // metres == the G-code's millimetre numbers
  return o;
}

Toolpath parse(const std::string& text, const ToolpathOptions& o = mm()) { return parse_gcode_text(text, o, "t.gcode"); }

void expect_point(const Vector3d& p, double x, double y, double z, double tol = 1e-9) {
  EXPECT_NEAR(p.x(), x, tol);
  EXPECT_NEAR(p.y(), y, tol);
  EXPECT_NEAR(p.z(), z, tol);
}

// The error a malformed line gives: its line number, the line's text and `what` in the message.
void expect_error(const std::string& text, int line, const std::string& what, const std::string& bad_line) {
  try {
    parse(text);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const ToolpathError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find("t.gcode:" + std::to_string(line) + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_NE(msg.find(bad_line), std::string::npos) << msg;
  }
}

TEST(Toolpath, AbsoluteAndRelativePositioning) {
  const Toolpath p = parse("G21\nG90\nG1 X10 Y0 F6000\nG91\nG1 X5 Y5\nG1 Z1\nG90\nG1 X0 Y0 Z0\n");
  ASSERT_EQ(p.segments.size(), 4u);
  expect_point(p.segments[0].start, 0, 0, 0);
  expect_point(p.segments[0].end, 10, 0, 0);
  expect_point(p.segments[1].end, 15, 5, 0);
  expect_point(p.segments[2].end, 15, 5, 1);
  expect_point(p.segments[3].end, 0, 0, 0);
  for (const auto& s : p.segments) EXPECT_FALSE(s.extruding);
  EXPECT_NEAR(p.travel_length, 10 + std::sqrt(50.0) + 1 + std::sqrt(15.0 * 15 + 5 * 5 + 1), 1e-9);
  EXPECT_EQ(p.extrude_length, 0.0);
  EXPECT_TRUE(p.layers.empty());
  EXPECT_EQ(p.layer_source, LayerSource::kNone);
  EXPECT_EQ(p.segments[1].layer, -1);
  EXPECT_EQ(p.lines, 8);
  EXPECT_EQ(p.segments[2].line, 6);
  EXPECT_TRUE(p.unknown_commands.empty());
}

TEST(Toolpath, AbsoluteAndRelativeExtrusion) {
  const Toolpath p = parse("M82\nG1 X10 E1\nG1 X20 E3\nM83\nG1 X30 E0.5\nG1 X40 E0.5\n");
  ASSERT_EQ(p.segments.size(), 4u);
  const double per_m[] = {0.1, 0.2, 0.05, 0.05};
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(p.segments[i].extruding) << i;
    EXPECT_NEAR(p.segments[i].e_per_m, per_m[i], 1e-12) << i;
  }
  EXPECT_NEAR(p.extruded_e, 4.0, 1e-12);
  EXPECT_NEAR(p.extrude_length, 40.0, 1e-12);
  EXPECT_EQ(p.retractions, 0);

  // G91 makes E relative too (Marlin); M82 after it makes E absolute again, XYZ stay relative.
  const Toolpath q = parse("G91\nG1 X1 E1\nG1 X1 E1\nM82\nG1 X1 E3\nG1 X1 E3\n");
  ASSERT_EQ(q.segments.size(), 4u);
  EXPECT_TRUE(q.segments[0].extruding);
  EXPECT_TRUE(q.segments[1].extruding);
  EXPECT_TRUE(q.segments[2].extruding);  // E 2 -> 3
  EXPECT_FALSE(q.segments[3].extruding);  // E 3 -> 3
  expect_point(q.segments[3].end, 4, 0, 0);
  EXPECT_NEAR(q.extruded_e, 3.0, 1e-12);
}

TEST(Toolpath, G92ResetsE) {
  const Toolpath p = parse("G1 X10 E5\nG92 E0\nG1 X20 E2\nG1 X30 E1.5\n");
  ASSERT_EQ(p.segments.size(), 3u);
  EXPECT_TRUE(p.segments[1].extruding);  // E 0 -> 2 after the reset, not a retraction from 5
  EXPECT_FALSE(p.segments[2].extruding);  // E 2 -> 1.5: a retraction while moving
  EXPECT_EQ(p.retractions, 1);
  EXPECT_NEAR(p.extruded_e, 7.0, 1e-12);
  EXPECT_NEAR(p.extrude_length, 20.0, 1e-12);
  EXPECT_NEAR(p.travel_length, 10.0, 1e-12);
}

TEST(Toolpath, G92OnAxesShiftsTheFrameAndKeepsThePathContinuous) {
  const Toolpath p = parse("G1 X10\nG92 X0 Y0\nG1 X5 Y5\nG92\nG1 X1\n");
  ASSERT_EQ(p.segments.size(), 3u);
  expect_point(p.segments[1].start, 10, 0, 0);
  expect_point(p.segments[1].end, 15, 5, 0);
  expect_point(p.segments[2].end, 16, 5, 0);
}

TEST(Toolpath, InchesScaleCoordinatesExtrusionAndFeed) {
  ToolpathOptions o;  // scale 1: real size
  const Toolpath p = parse("G20\nG1 X1 F60\nG1 X2 E0.1\nG21\nG1 X60.8\n", o);
  ASSERT_EQ(p.segments.size(), 3u);
  expect_point(p.segments[0].end, 0.0254, 0, 0, 1e-15);
  EXPECT_NEAR(p.segments[0].speed, 0.0254, 1e-15);  // 60 in/min = 1 in/s
  EXPECT_NEAR(p.segments[1].e_per_m, 2.54 / 0.0254, 1e-9);
  EXPECT_NEAR(p.extruded_e, 2.54, 1e-12);
  expect_point(p.segments[2].end, 0.0608, 0, 0, 1e-15);
  EXPECT_NEAR(p.segments[2].speed, 0.0254, 1e-15);  // F stays 1524 mm/min after G21
}

TEST(Toolpath, RetractionAndUnretractionAreNotExtrusion) {
  const Toolpath p = parse(
      "M83\nG1 Z0.2 F600\nG1 X10 E1 F1200\nG1 E-0.8 F2100\nG1 Z0.6\nG1 X20 Y10\nG1 Z0.2\nG1 E0.8\n"
      "G1 X30 E1\nG1 X35 E-0.5\nG1 E0.5\n");
  ASSERT_EQ(p.segments.size(), 7u);
  const bool ext[] = {false, true, false, false, false, true, false};
  for (int i = 0; i < 7; ++i) EXPECT_EQ(p.segments[i].extruding, ext[i]) << i;
  EXPECT_EQ(p.retractions, 2);
  EXPECT_EQ(p.unretractions, 2);
  EXPECT_NEAR(p.extruded_e, 2.0, 1e-12);
  EXPECT_NEAR(p.extrude_length, 20.0, 1e-12);
  EXPECT_EQ(p.segments[2].e_per_m, 0.0);
  ASSERT_EQ(p.layers.size(), 1u);  // the Z hop is travel: no layer
  EXPECT_NEAR(p.layers[0].z, 0.2, 1e-12);
}

TEST(Toolpath, TravelAndExtrusionBounds) {
  const Toolpath p = parse("G0 X-5 Y-5 Z1\nG1 Z0.2\nG1 X5 E1\nG1 Y5 E2\nG0 X50 Y50 Z10\n");
  EXPECT_EQ(p.extruding_segments(), 2);
  expect_point(p.extrude_bounds.min, -5, -5, 0.2);
  expect_point(p.extrude_bounds.max, 5, 5, 0.2);
  expect_point(p.bounds.min, -5, -5, 0);
  expect_point(p.bounds.max, 50, 50, 10);
  expect_point(p.extrude_bounds.size(), 10, 10, 0);
}

// The polyline of arc segments [first, last) (last 0: to the end): its length, and every
// vertex's and chord midpoint's distance from `centre` within [r - tol, r].
double check_arc(const Toolpath& p, std::size_t first, const Vector3d& centre, double r, double tol,
                 std::size_t last = 0) {
  double len = 0;
  for (std::size_t i = first; i < (last ? last : p.segments.size()); ++i) {
    const auto& s = p.segments[i];
    len += s.length();
    EXPECT_NEAR((s.end - centre).head<2>().norm(), r, 1e-9) << i;
    const double mid = ((s.start + s.end) / 2 - centre).head<2>().norm();
    EXPECT_LE(mid, r + 1e-9) << i;
    EXPECT_GE(mid, r - tol - 1e-9) << i;
  }
  return len;
}

// How much shorter than the arc its chords may be: a chord of sagitta s over angle t is shorter
// by about t s / 3, so over a sweep by at most sweep * tol / 3.
double chord_deficit(double sweep, double tol) { return sweep * tol / 3 * 1.01; }

TEST(Toolpath, ArcIJQuarterCircle) {
  const Toolpath p = parse("G1 X10 Y0\nG3 X0 Y10 I-10 J0 E2\n");
  ASSERT_GE(p.segments.size(), 3u);
  EXPECT_EQ(p.arcs, 1);
  const double len = check_arc(p, 1, Vector3d::Zero(), 10, 0.1);
  EXPECT_NEAR(len, kPi * 10 / 2, 0.1);
  EXPECT_LT(len, kPi * 10 / 2);
  expect_point(p.segments.back().end, 0, 10, 0, 0);
  EXPECT_GT(p.segments[2].end.x(), 0);  // counter-clockwise: through the first quadrant
  EXPECT_GT(p.segments[2].end.y(), 0);
  for (std::size_t i = 1; i < p.segments.size(); ++i) {
    EXPECT_TRUE(p.segments[i].extruding);
    EXPECT_EQ(p.segments[i].line, 2);
  }
  EXPECT_NEAR(p.extruded_e, 2.0, 1e-9);
  EXPECT_NEAR(p.extrude_length, len, 1e-12);

  // Clockwise back; a tighter tolerance gives more chords and a closer length.
  ToolpathOptions fine = mm();
  fine.chord_tolerance_mm = 0.001;
  const Toolpath q = parse("G1 X0 Y10\nG2 X10 Y0 I0 J-10\n", fine);
  const double qlen = check_arc(q, 1, Vector3d::Zero(), 10, 0.001);
  EXPECT_GT(q.segments.size(), p.segments.size());
  EXPECT_NEAR(qlen, kPi * 10 / 2, 0.001);
  expect_point(q.segments.back().end, 10, 0, 0, 0);
  EXPECT_GT(q.segments[2].end.x(), 0);
  EXPECT_GT(q.segments[2].end.y(), 0);
  EXPECT_FALSE(q.segments[1].extruding);  // no E: travel

  // Helix: Z moves linearly along the arc.
  const Toolpath h = parse("G1 X10 Y0\nG3 X0 Y10 Z2 I-10 J0\n");
  expect_point(h.segments.back().end, 0, 10, 2, 0);
  EXPECT_GT(h.segments[1].end.z(), 0);
  EXPECT_LT(h.segments[1].end.z(), 2);
}

TEST(Toolpath, ArcRFormMinorAndMajor) {
  // From (0,0) to (10,10) with radius 10: clockwise R>0 is the minor arc about (10,0), R<0 the
  // major arc about (0,10); counter-clockwise the other way round.
  const Toolpath minor_arc = parse("G2 X10 Y10 R10\n");
  EXPECT_NEAR(check_arc(minor_arc, 0, Vector3d(10, 0, 0), 10, 0.1), kPi * 10 / 2, 0.1);
  expect_point(minor_arc.segments.back().end, 10, 10, 0, 0);
  const Toolpath major_arc = parse("G2 X10 Y10 R-10\n");
  EXPECT_NEAR(check_arc(major_arc, 0, Vector3d(0, 10, 0), 10, 0.1), 3 * kPi * 10 / 2, chord_deficit(3 * kPi / 2, 0.1));
  expect_point(major_arc.segments.back().end, 10, 10, 0, 0);
  EXPECT_LT(major_arc.segments[1].end.x(), 0);  // the major arc swings out to x < 0
  const Toolpath ccw = parse("G3 X10 Y10 R10\n");
  EXPECT_NEAR(check_arc(ccw, 0, Vector3d(0, 10, 0), 10, 0.1), kPi * 10 / 2, 0.1);
  const Toolpath ccw_major = parse("G3 X10 Y10 R-10\n");
  EXPECT_NEAR(check_arc(ccw_major, 0, Vector3d(10, 0, 0), 10, 0.1), 3 * kPi * 10 / 2,
              chord_deficit(3 * kPi / 2, 0.1));
  // R a little short of half the chord (within the radius tolerance): a semicircle on the chord.
  const Toolpath half = parse("G1 X-5\nG2 X5 R4.99\n");
  EXPECT_NEAR(check_arc(half, 1, Vector3d(0, 0, 0), 5, 0.1), kPi * 5, chord_deficit(kPi, 0.1));
  EXPECT_GT(half.segments[2].end.y(), 0);  // clockwise from (-5, 0): over the top
}

TEST(Toolpath, FullCircle) {
  const Toolpath p = parse("G1 X10 Y0\nG2 X10 Y0 I-10 J0 E1\n");
  ASSERT_GE(p.segments.size(), 5u);
  const double len = check_arc(p, 1, Vector3d::Zero(), 10, 0.1);
  EXPECT_NEAR(len, 2 * kPi * 10, chord_deficit(2 * kPi, 0.1));
  EXPECT_LT(len, 2 * kPi * 10);
  expect_point(p.segments.back().end, 10, 0, 0, 0);
  EXPECT_LT(p.segments[2].end.y(), 0);  // clockwise: down first
  EXPECT_NEAR(p.extruded_e, 1.0, 1e-9);
  // Without X Y the end is the start too; a circle smaller than the tolerance still gets 4 chords.
  const Toolpath q = parse("G1 X10 Y0\nG3 I-10\nG3 I-0.01\n");
  const std::size_t big = p.segments.size();  // the same circle, the other way
  ASSERT_EQ(q.segments.size(), big + 4);
  EXPECT_NEAR(check_arc(q, 1, Vector3d::Zero(), 10, 0.1, big), 2 * kPi * 10, chord_deficit(2 * kPi, 0.1));
  EXPECT_GT(q.segments[2].end.y(), 0);  // counter-clockwise: up first
  EXPECT_NEAR(check_arc(q, big, Vector3d(9.99, 0, 0), 0.01, 0.01), 4 * std::sqrt(2.0) * 0.01, 1e-9);
  expect_point(q.segments.back().end, 10, 0, 0, 0);
}

TEST(Toolpath, LayersFromZChanges) {
  const Toolpath p = parse(
      "G1 Z0.2 F600\nG1 X10 E1\nG1 Y10 E2\nG1 Z0.4\nG1 X0 E3\nG1 Z0.8\nG1 X5\nG1 Z0.4\nG1 Y0 E4\n"
      "G1 Z0.6\nG1 X10 E5\n");
  ASSERT_EQ(p.segments.size(), 11u);
  ASSERT_EQ(p.layers.size(), 3u);
  EXPECT_EQ(p.layer_source, LayerSource::kZ);
  const double z[] = {0.2, 0.4, 0.6};
  const int first[] = {0, 3, 9}, last[] = {2, 8, 10};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(p.layers[i].index, i);
    EXPECT_NEAR(p.layers[i].z, z[i], 1e-12);
    EXPECT_EQ(p.layers[i].first_segment, first[i]);
    EXPECT_EQ(p.layers[i].last_segment, last[i]);
    for (int k = first[i]; k <= last[i]; ++k) EXPECT_EQ(p.segments[k].layer, i) << k;
  }
  EXPECT_NEAR(p.layers[0].extrude_length, 20, 1e-12);
  EXPECT_NEAR(p.layers[1].extrude_length, 20, 1e-12);
}

TEST(Toolpath, LayersFromSlicerComments) {
  // PrusaSlicer: ;LAYER_CHANGE and ;Z: before every layer (two comments, one change).
  const Toolpath prusa = parse(
      ";LAYER_CHANGE\n;Z:0.2\n;HEIGHT:0.2\nG1 Z0.2\nG1 X10 E1\n;LAYER_CHANGE\n;Z:0.4\nG1 Z0.4\nG1 X0 E2\n"
      ";LAYER_CHANGE\n;Z:0.6\nG1 Z0.6\nG1 X10 E3\n");
  ASSERT_EQ(prusa.layers.size(), 3u);
  EXPECT_EQ(prusa.layer_source, LayerSource::kComments);
  EXPECT_NEAR(prusa.layers[2].z, 0.6, 1e-12);

  // Cura, spiralised: Z rises while extruding. The comments say 3 layers; the Z rule alone sees 4.
  const std::string body[] = {"G1 Z0.2\nG1 X10 E1\n", "G1 X10 Y10 Z0.3 E2\nG1 X0 Y10 Z0.4 E3\n", "G1 X0 Y0 Z0.5 E4\n"};
  const Toolpath cura = parse(";LAYER_COUNT:3\n;LAYER:0\n" + body[0] + ";LAYER:1\n" + body[1] + ";LAYER:2\n" + body[2]);
  ASSERT_EQ(cura.layers.size(), 3u);
  EXPECT_EQ(cura.layer_source, LayerSource::kComments);
  EXPECT_EQ(cura.layers[1].first_segment, 2);
  EXPECT_EQ(cura.layers[1].last_segment, 3);
  const Toolpath plain = parse(";LAYER_COUNT:3\n" + body[0] + body[1] + body[2]);
  EXPECT_EQ(plain.layers.size(), 4u);
  EXPECT_EQ(plain.layer_source, LayerSource::kZ);

  // A purge line before the first comment is a layer by the Z rule; a comment with no extrusion
  // after it is no layer.
  const Toolpath purge = parse("G1 Z0.3\nG1 X50 E5\n;LAYER:0\nG1 Z0.2\nG1 X10 E6\n;LAYER:1\nG1 Z5\n");
  ASSERT_EQ(purge.layers.size(), 2u);
  EXPECT_NEAR(purge.layers[0].z, 0.3, 1e-12);
  EXPECT_NEAR(purge.layers[1].z, 0.2, 1e-12);
  EXPECT_EQ(purge.layers[1].last_segment, 4);
}

TEST(Toolpath, ScaleAndSpeedOverride) {
  ToolpathOptions o;
  o.scale = 10;
  const std::string g = "G1 X40 Y0 F3000 E1\nG0 X40 Y40 F6000\nG1 X0 Y40 E2\n";
  const Toolpath p = parse(g, o);
  ASSERT_EQ(p.segments.size(), 3u);
  expect_point(p.segments[0].end, 0.4, 0, 0, 1e-15);  // 40 mm at scale 10: 0.4 m
  EXPECT_NEAR(p.segments[0].speed, 0.5, 1e-12);       // 50 mm/s at scale 10
  EXPECT_NEAR(p.segments[1].speed, 1.0, 1e-12);
  EXPECT_NEAR(p.segments[2].speed, 1.0, 1e-12);  // F is modal
  EXPECT_NEAR(p.segments[0].e_per_m, 1 / 0.4, 1e-12);  // E mm per metre of the scaled path
  EXPECT_NEAR(p.extrude_length, 0.8, 1e-12);
  o.print_speed = 0.2;
  const Toolpath q = parse(g, o);
  EXPECT_EQ(q.segments[0].speed, 0.2);
  EXPECT_NEAR(q.segments[1].speed, 1.0, 1e-12);  // travel keeps its F
  EXPECT_EQ(q.segments[2].speed, 0.2);
  o.travel_speed = 1.5;
  EXPECT_EQ(parse(g, o).segments[1].speed, 1.5);
  // No F yet: speed 0 (not set).
  EXPECT_EQ(parse("G1 X1\n", mm()).segments[0].speed, 0.0);
}

TEST(Toolpath, UnknownCommandsAreCounted) {
  const Toolpath p = parse(
      "M104 S200\nM140 S60\nM104 S210 ; again\nM106 S255\nT0\nG29\nG4 P100\nM117 Hello, world!\nG1 X1 S1\n"
      "PRINT_START BED=60\nM862.3 P \"MK3S\"\nG04 P1\n");
  const std::map<std::string, int> want = {{"M104", 2}, {"M140", 1}, {"M106", 1}, {"T0", 1}, {"G29", 1},
                                           {"G4", 2},   {"M117", 1}, {"G1 S", 1}, {"PRINT_START", 1},
                                           {"M862.3", 1}};
  EXPECT_EQ(p.unknown_commands, want);
  EXPECT_EQ(p.segments.size(), 1u);
}

TEST(Toolpath, CommentsLineNumbersChecksumsAndCase) {
  const Toolpath p = parse("G1 (to x) X10 ; done\nN2 G1 Y10*41\ng1 x0 y0\n(alone)\n%\n\n");
  ASSERT_EQ(p.segments.size(), 3u);
  expect_point(p.segments[1].end, 10, 10, 0);
  expect_point(p.segments[2].end, 0, 0, 0);
  EXPECT_EQ(p.lines, 6);
  EXPECT_TRUE(p.unknown_commands.empty());
}

TEST(Toolpath, HomeIsATravelToTheOrigin) {
  const Toolpath p = parse("G1 X10 Y10 Z5\nG28 Z\nG28 X Y\nG1 X10 Y10 Z5\nG28\nG28 W\n");
  ASSERT_EQ(p.segments.size(), 5u);
  expect_point(p.segments[1].end, 10, 10, 0);
  expect_point(p.segments[2].end, 0, 0, 0);
  expect_point(p.segments[4].end, 0, 0, 0);
  EXPECT_FALSE(p.segments[4].extruding);
  EXPECT_EQ(p.unknown_commands.at("G28 W"), 1);
}

TEST(Toolpath, MalformedLinesNameTheLine) {
  const std::string ok = "G21\nG1 X1 Y1\n";  // lines 1-2; the bad line is line 3
  expect_error(ok + "G1 X1.2.3\n", 3, "malformed number 'X1.2.3'", "'G1 X1.2.3'");
  expect_error(ok + "G1 Xabc\n", 3, "X has no number", "'G1 Xabc'");
  expect_error(ok + "G1 X\n", 3, "X has no number", "'G1 X'");
  expect_error(ok + "G1 X1 X2\n", 3, "given twice", "'G1 X1 X2'");
  expect_error(ok + "G2 X10 Y10\n", 3, "needs I and J", "'G2 X10 Y10'");
  expect_error(ok + "G2 X10 Y10 I1 R2\n", 3, "both", "'G2 X10 Y10 I1 R2'");
  expect_error(ok + "G2 X11 Y1 I3 J0\n", 3, "differ", "'G2 X11 Y1 I3 J0'");  // radius 3 at the start, 7 at the end
  expect_error(ok + "G2 X11 Y1 R2\n", 3, "too small", "'G2 X11 Y1 R2'");
  expect_error(ok + "G2 R5\n", 3, "cannot end where it starts", "'G2 R5'");
  expect_error(ok + "G2 X5 I0 J0\n", 3, "zero radius", "'G2 X5 I0 J0'");
  expect_error(ok + "G2 X5 Y5 I1 P2\n", 3, "P (extra turns)", "'G2 X5 Y5 I1 P2'");
  expect_error(ok + "G18\n", 3, "XY plane", "'G18'");
  expect_error(ok + "G1 X1 (unclosed\n", 3, "unclosed", "'G1 X1 (unclosed'");
  expect_error(ok + "G1 F0\n", 3, "must be > 0", "'G1 F0'");
  expect_error(ok + "G\n", 3, "has no number", "'G'");
  expect_error(ok + "12 X1\n", 3, "expected a command word", "'12 X1'");
  expect_error(ok + "G1 X1 =2\n", 3, "unexpected character", "'G1 X1 =2'");
  expect_error(ok + "G1.2.3 X1\n", 3, "malformed command word", "'G1.2.3 X1'");
  expect_error("G1 X1\r\nG1 X-\r\n", 2, "X has no number", "'G1 X-'");
}

TEST(Toolpath, OptionsAreChecked) {
  ToolpathOptions o;
  o.scale = 0;
  EXPECT_THROW(parse("G1 X1\n", o), ToolpathError);
  o = ToolpathOptions{};
  o.chord_tolerance_mm = 0;
  EXPECT_THROW(parse("G1 X1\n", o), ToolpathError);
  EXPECT_THROW(read_gcode_file("/nonexistent/part.gcode"), ToolpathError);
}

Toolpath parse_csv(const std::string& text, const ToolpathOptions& o = {}) {
  std::istringstream in(text);
  return parse_toolpath_csv(in, o, "t.csv");
}

TEST(ToolpathCsv, PointsFormSegments) {
  const Toolpath p = parse_csv("x,y,z,extrude,speed\n0,0,0,0,0\n1,0,0,1,0.5\n\n1,1,0,0,2\n1,1,0,1,3\n1,1,0.5,1,0.5\n");
  ASSERT_EQ(p.segments.size(), 3u);  // the zero-length row makes no segment
  EXPECT_TRUE(p.segments[0].extruding);
  EXPECT_EQ(p.segments[0].speed, 0.5);
  EXPECT_EQ(p.segments[0].line, 3);
  EXPECT_FALSE(p.segments[1].extruding);
  EXPECT_EQ(p.segments[1].speed, 2.0);
  EXPECT_EQ(p.segments[1].line, 5);
  EXPECT_NEAR(p.extrude_length, 1.5, 1e-15);
  EXPECT_NEAR(p.travel_length, 1.0, 1e-15);
  ASSERT_EQ(p.layers.size(), 2u);  // Z rule: 0 and 0.5
  EXPECT_EQ(p.layer_source, LayerSource::kZ);
  EXPECT_EQ(p.lines, 7);

  const Toolpath q = parse_csv("x,y,z,extrude\n0,0,0,0\n1,0,0,1\n");
  ASSERT_EQ(q.segments.size(), 1u);
  EXPECT_EQ(q.segments[0].speed, 0.0);
  ToolpathOptions o;
  o.print_speed = 0.3;
  o.scale = 10;  // not applied to CSV
  const Toolpath r = parse_csv("x,y,z,extrude,speed\n0,0,0,0,0\n1,0,0,1,0.5\n", o);
  EXPECT_EQ(r.segments[0].speed, 0.3);
  expect_point(r.segments[0].end, 1, 0, 0, 0);
}

TEST(ToolpathCsv, RejectsBadRows) {
  auto expect_csv_error = [](const std::string& text, int line, const std::string& what) {
    try {
      parse_csv(text);
      ADD_FAILURE() << "no error for:\n" << text;
    } catch (const ToolpathError& e) {
      EXPECT_EQ(e.line(), line) << e.what();
      EXPECT_NE(std::string(e.what()).find("t.csv:" + std::to_string(line) + ":"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_csv_error("x,y,extrude\n", 1, "must start with x,y,z,extrude");
  expect_csv_error("x,y,z,extrude,colour\n", 1, "unknown column 'colour'");
  expect_csv_error("x,y,z,extrude,speed,speed\n", 1, "given twice");
  expect_csv_error("x,y,z,extrude\n0,0,0,0\n1,0,0\n", 3, "expected 4 fields");
  expect_csv_error("x,y,z,extrude\n0,0,0,0\n1,abc,0,1\n", 3, "'abc' is not a number");
  expect_csv_error("x,y,z,extrude\n0,0,0,0\n1,1.2.3,0,1\n", 3, "is not a number");
  expect_csv_error("x,y,z,extrude\n0,0,0,2\n", 2, "extrude must be 0 or 1");
  expect_csv_error("x,y,z,extrude,speed\n0,0,0,0,-1\n", 2, "speed must be >= 0");
  EXPECT_THROW(parse_csv(""), ToolpathError);
}

void expect_same(const Toolpath& a, const Toolpath& b) {
  ASSERT_EQ(a.segments.size(), b.segments.size());
  for (std::size_t i = 0; i < a.segments.size(); ++i) {
    const auto &s = a.segments[i], &t = b.segments[i];
    EXPECT_EQ(s.start, t.start) << i;
    EXPECT_EQ(s.end, t.end) << i;
    EXPECT_EQ(s.extruding, t.extruding) << i;
    EXPECT_EQ(s.speed, t.speed) << i;
    EXPECT_EQ(s.e_per_m, t.e_per_m) << i;
    EXPECT_EQ(s.layer, t.layer) << i;
  }
  ASSERT_EQ(a.layers.size(), b.layers.size());
  for (std::size_t i = 0; i < a.layers.size(); ++i) {
    EXPECT_EQ(a.layers[i].z, b.layers[i].z);
    EXPECT_EQ(a.layers[i].first_segment, b.layers[i].first_segment);
    EXPECT_EQ(a.layers[i].last_segment, b.layers[i].last_segment);
  }
  EXPECT_EQ(a.extrude_length, b.extrude_length);
  EXPECT_EQ(a.travel_length, b.travel_length);
}

class ToolpathCsvRoundTrip : public ::testing::TestWithParam<double> {};

// At scale 10, and at 0.001 where the CSV writer writes the small numbers with exponents.
TEST_P(ToolpathCsvRoundTrip, SameSegmentsAndLayers) {
  ToolpathOptions o;
  o.scale = GetParam();
  const Toolpath g = parse_gcode_text(
      "M83\n;LAYER:0\nG1 Z0.2 F600\nG1 X10 Y3 E1 F1200\nG2 X20 Y3 I5 J0 E1.3\nG1 E-0.8\nG0 Z0.6 F9000\n"
      "G0 X0 Y0\nG0 Z0.2\nG1 E0.8\nG1 X0 Y10 Z0.3 E1\n;LAYER:1\nG1 Z0.4\nG3 X0 Y10 I1 J1 E3\nG0 Z5\n",
      o);
  ASSERT_EQ(g.layers.size(), 2u);
  std::ostringstream text;
  {
    CsvWriter w(text, "csv", toolpath_csv_columns());
    write_toolpath_csv(g, w);
    w.close();
  }
  EXPECT_EQ(text.str().substr(0, text.str().find('\n')), "x,y,z,extrude,speed,e_per_m,layer,line");
  const Toolpath back = parse_csv(text.str());
  EXPECT_EQ(back.layer_source, LayerSource::kCsvColumn);
  expect_same(g, back);
  // Written again, the same bytes.
  std::ostringstream again;
  {
    CsvWriter w(again, "csv", toolpath_csv_columns());
    write_toolpath_csv(back, w);
    w.close();
  }
  std::string a = text.str(), b = again.str();
  // The line column differs (G-code lines vs CSV lines); compare everything before it.
  auto strip_line = [](const std::string& s) {
    std::istringstream in(s);
    std::string out, row;
    while (std::getline(in, row)) out += row.substr(0, row.rfind(',')) + "\n";
    return out;
  };
  EXPECT_EQ(strip_line(a), strip_line(b));
  if (o.scale < 0.01) {
    EXPECT_NE(a.find("e-0"), std::string::npos);  // exponents were read back
  }
}
INSTANTIATE_TEST_SUITE_P(Scales, ToolpathCsvRoundTrip, ::testing::Values(10.0, 0.001));

TEST(ToolpathCsv, NumbersWithExponents) {
  const Toolpath p = parse_csv("x,y,z,extrude,speed,e_per_m\n0,0,0,0,0,0\n1e-5,0,0,1,+2.5E-1,6.4348991811841444e-06\n");
  ASSERT_EQ(p.segments.size(), 1u);
  EXPECT_EQ(p.segments[0].end.x(), 1e-5);
  EXPECT_EQ(p.segments[0].speed, 0.25);
  EXPECT_EQ(p.segments[0].e_per_m, 6.4348991811841444e-06);
  EXPECT_THROW(parse_csv("x,y,z,extrude\n0,0,0,0\ninf,0,0,1\n"), ToolpathError);
  EXPECT_THROW(parse_csv("x,y,z,extrude\n0,0,0,0\nnan,0,0,1\n"), ToolpathError);
  EXPECT_THROW(parse_csv("x,y,z,extrude\n0,0,0,0\n0x10,0,0,1\n"), ToolpathError);
}

}  // namespace
}  // namespace skyforge::sim
