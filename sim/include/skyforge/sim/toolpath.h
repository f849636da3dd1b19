// Toolpaths from real slicers: the G-code desktop slicers write (PrusaSlicer, Slic3r, Cura), or
// a plain CSV of points, read into one list of straight segments in metres with what each one
// does (extrude or travel), how fast, on which layer and from which source line. Pure: no DDS,
// no threads, no clock; the only I/O is the stream (or the file) it is given.
//
// G-code subset (docs/SIMULATOR.md, "Toolpaths (G-code)"):
//   G0/G1 X Y Z E F          linear moves (F is modal and shared by G0 and G1, units per minute)
//   G2/G3 X Y Z E F I J|R    XY-plane arcs, clockwise / counter-clockwise seen from +Z; I J is
//                            the centre's offset from the start (end == start: a full circle), R
//                            the radius (R > 0 the minor arc, R < 0 the major one); discretised
//                            into chords whose sagitta is at most chord_tolerance_mm; Z and E
//                            move linearly along the arc (helices)
//   G17                      XY plane (the only one: G18/G19 are errors)
//   G20/G21                  inch / millimetre units (every later coordinate, E and F)
//   G28 [X Y Z]              home: a travel to the machine origin on the named axes (all three
//                            when none is named); bare letters are allowed here
//   G90/G91                  absolute / relative positioning of X Y Z and E (as Marlin does);
//   M82/M83                  then absolute / relative E alone (slicers write M82/M83 after G90)
//   G92 [X Y Z E]            set the current position without moving (no axis: all four to 0);
//                            on X Y Z it shifts the coordinate frame, so the path stays continuous
// Everything else (M104, M140, M106, T0, G4, G29, ...) is counted per command word in
// Toolpath::unknown_commands, its parameters unread; a parameter of a supported command that
// means nothing here (G1 S, G2 K) is counted too, as "G1 S". Comments (';' to the end of the line
// and '( ... )') are stripped; a leading N word and a trailing '*checksum' are dropped; letters
// may be lower case. The tool starts at the origin with E = 0, absolute coordinates, absolute E,
// millimetres and no feed rate (speed 0 until the first F).
//
// Extrusion and travel: a move extrudes when it moves and E increases. E decreasing is a
// retraction (counted; with motion, e.g. a wipe or a Z lift, the move is travel); E increasing
// with no motion is an un-retraction / prime (counted, no segment); a move with no E increase is
// travel (nozzle off). Zero-length moves make no segment.
//
// Layers: once the file has shown a layer comment (";LAYER_CHANGE", ";LAYER:<n>", ";Z:<z>", as
// PrusaSlicer, Slic3r's descendants and Cura write them), each comment arms a layer change and
// the next extruding segment starts the new layer (several comments before one extrusion are one
// change; a layer with no extrusion is no layer). Before the first comment, and in files without
// any, a new layer starts at an extruding segment whose end Z differs from the current layer's by
// more than layer_z_tolerance_mm; travel (a Z hop) never starts a layer. A layer's z is the end Z
// of its first extruding segment. Layers partition the segments: a layer begins right after the
// previous layer's last extruding segment (so the travel to it, a Z hop included, is part of it),
// the first layer also holds what comes before it and the last one what comes after.
//
// Units: slicer millimetres to metres with `scale` (metres = mm * scale / 1000; scale 10 turns
// a 40 mm box into 0.4 m). Speeds in m/s of the scaled path.
//
// CSV path format (metres, already at scale: `scale` does not apply), finite decimal numbers
// (exponents allowed, as the CSV writer writes them below 1e-4):
//   x,y,z,extrude[,speed][,e_per_m][,layer][,line]
// The first four columns in this order, then any of the optional ones by name (no others). Each
// row is a point; consecutive rows form a segment that takes extrude (0/1), speed (m/s, 0: unset)
// and e_per_m from its end row; the first row is the start; blank lines are skipped. With a layer
// column each change of its value marks a layer change as a layer comment does, else layers
// follow the Z rule (layer_z_tolerance_mm read as mm of the CSV's metres). A line column is
// accepted and ignored (a segment's line is its CSV line). write_toolpath_csv() writes this
// format with every column, so its output reads back into the same segments and layers.
#pragma once

#include <Eigen/Core>
#include <istream>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "skyforge/common/csv.h"

namespace skyforge::sim {

// Bad input (a malformed G-code or CSV line, a file that cannot be read): the message names the
// source, the line number and the line's text.
class ToolpathError : public std::runtime_error {
 public:
  ToolpathError(const std::string& message, int line) : std::runtime_error(message), line_(line) {}
  int line() const { return line_; }  // 1-based source line, 0 when not about one line

 private:
  int line_;
};

struct ToolpathOptions {
  double scale = 1.0;                  // metres = slicer mm * scale / 1000; > 0
  double print_speed = 0.0;            // m/s; > 0 replaces the speed of every extruding segment
  double travel_speed = 0.0;           // m/s; > 0 replaces the speed of every travel segment
  double chord_tolerance_mm = 0.1;     // arcs: largest sagitta of a chord, slicer mm; > 0
  double arc_radius_tolerance_mm = 0.05;  // I J arcs: |end radius - start radius| allowed, mm,
                                          // or 0.1 % of the radius where that is larger; R arcs:
                                          // how far a chord may exceed the diameter
  double layer_z_tolerance_mm = 1e-3;  // Z rule: a smaller change is the same layer
};

struct ToolpathSegment {
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d end = Eigen::Vector3d::Zero();    // m
  bool extruding = false;
  double e_per_m = 0.0;  // E (mm of filament, as the slicer counts it) per metre of this path; 0 for travel
  double speed = 0.0;    // m/s after scaling and overrides; 0: not set
  int layer = -1;        // index into Toolpath::layers (-1 only when the path has no extrusion)
  int line = 0;          // 1-based source line
  double length() const { return (end - start).norm(); }
};

struct ToolpathLayer {
  int index = 0;
  double z = 0.0;           // m: end Z of the layer's first extruding segment
  int first_segment = 0;    // inclusive
  int last_segment = 0;     // inclusive
  double extrude_length = 0.0;  // m
};

struct Bounds {
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();
  bool empty = true;
  void add(const Eigen::Vector3d& p);
  Eigen::Vector3d size() const { return empty ? Eigen::Vector3d(Eigen::Vector3d::Zero()) : Eigen::Vector3d(max - min); }
};

// What drove the layers: none (no extrusion), Z changes only, the slicer's layer comments (after
// the first one; see above), the CSV layer column.
enum class LayerSource { kNone, kZ, kComments, kCsvColumn };
const char* to_string(LayerSource s);

struct Toolpath {
  std::vector<ToolpathSegment> segments;
  std::vector<ToolpathLayer> layers;
  double extrude_length = 0.0;  // m of extruding path
  double travel_length = 0.0;   // m of travel path
  double extruded_e = 0.0;      // E of the extruding moves, mm of filament (retractions excluded)
  Bounds extrude_bounds;        // of the extruding segments (the part, with skirt/brim/purge)
  Bounds bounds;                // of every segment (travel included)
  std::map<std::string, int> unknown_commands;  // command word (or "G1 S") -> lines
  int lines = 0;                // lines read
  int retractions = 0;          // moves that lowered E
  int unretractions = 0;        // moves that raised E without moving
  int arcs = 0;                 // G2/G3 commands
  LayerSource layer_source = LayerSource::kNone;
  int extruding_segments() const;
};

// G-code from a stream; `source` names it in errors ("<source>:<line>: ...").
Toolpath parse_gcode(std::istream& in, const ToolpathOptions& options = {}, std::string_view source = "gcode");
Toolpath parse_gcode_text(std::string_view text, const ToolpathOptions& options = {},
                          std::string_view source = "gcode");
Toolpath read_gcode_file(const std::string& path, const ToolpathOptions& options = {});

// The CSV path format above (options.scale is not used; the speed overrides are).
Toolpath parse_toolpath_csv(std::istream& in, const ToolpathOptions& options = {}, std::string_view source = "csv");
Toolpath read_toolpath_csv_file(const std::string& path, const ToolpathOptions& options = {});

// x,y,z,extrude,speed,e_per_m,layer,line: the start point, then one row per segment end.
const std::vector<std::string>& toolpath_csv_columns();
void write_toolpath_csv(const Toolpath& path, CsvWriter& out);

}  // namespace skyforge::sim
