// What one episode of the printing task flies (docs/SIMULATOR.md, "Printing a part"): the
// design on the plate, the reference its nozzle tracks, the material per unit of the slicer's E
// and the nozzle offset; and the random toolpaths a printing stage trains on. Pure: every
// random draw from the Rng given.
#pragma once

#include <memory>

#include "skyforge/common/rng.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/sim/reference.h"
#include "skyforge/sim/toolpath.h"
#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

// Immutable once made; an environment state holds it by shared_ptr (copies of a state share it).
struct PrintEpisode {
  PrintEpisode(Toolpath design, const ReferenceLimits& limits, double kg_per_e, const Vec3& nozzle_offset);
  Toolpath path;        // the design in the world (on the plate)
  Reference reference;
  double kg_per_e;      // kg of material per unit of the slicer's E
  Vec3 offset;          // the nozzle tip in the body frame, m
};

// The nozzle tip: tip = p + R(q) offset (offset in the body frame).
inline Vec3 nozzle_tip(const Vec3& body_position, const Quat& attitude, const Vec3& offset) {
  return body_position + attitude * offset;
}

// Whether material fed with the reference on `layer` lands as bead at tip `tip`: the tip within
// `standoff` of the layer's height (a layer < 0, the approach, has no height: always). The
// rule of PrintJob's bead and the dashboard's print view.
bool lays_bead(const PrintEpisode& ep, int layer, const Vec3& tip, double standoff);

// The curriculum stage a print flies in: the one named print.stage (empty: the start stage).
// Throws ReferenceError for a name no stage has.
int print_stage(const config::Experiment& cfg);

// The reference limits of config.print (the approach and the hold included).
ReferenceLimits reference_limits(const config::Print& p);

// The toolpath moved by dz (every segment, layer and bound).
Toolpath raised(const Toolpath& path, double dz);

// A whole part: `path` (the slicer's) raised onto the plate, the reference under print's limits,
// the part's material (print.material) spread over its E. Throws ReferenceError for a path with
// no extrusion or no E.
std::shared_ptr<const PrintEpisode> part_episode(const Toolpath& path, const config::Print& print);

// A training episode: print.train_layers layers 3 mm apart on the plate, each one shape centred
// on the origin (a polygon of 3-8 corners at random angles, so some sharp and some shallow; an
// arc of 180-360 degrees in 2-degree chords; a zig-zag infill of 3-6 lines), joined by travel with a
// climb, at one speed drawn from print.train_speed, E = 1 per metre; the reference starts with
// the approach of a print (a hold of train_hold seconds at print.approach_height, the descent)
// and drains train_kg_per_m per metre.
std::shared_ptr<const PrintEpisode> training_episode(const config::Print& print, Rng& rng);

}  // namespace skyforge::sim
