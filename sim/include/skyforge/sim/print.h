// Printing a part (docs/SIMULATOR.md, "Printing a part"): the nozzle under the body, the bead it
// lays, how far that bead is from the design, and one whole print flown on the environment's
// plant. Pure: no clock, no I/O, every random draw from the seed given.
//
// Nozzle. The tip sits at config.print.nozzle_offset in the body frame: tip = p + R(q) offset,
// so tilting moves it (at 0.15 m under the body, 5 degrees move it 13 mm).
//
// Extruder and bead. The extruder follows the reference (sim/reference.h), as a printer's does
// the G-code: over a step, the material fed is kg_per_e times the slicer's E that the reference
// passes (kg_per_e = print.material / the reference's E: the part's material is exactly the
// reservoir at the start). It leaves the payload (the mass drains in flight; the reaction force
// F = mdot exit_speed pushes the body up) and is laid along the tip's path over the step when the
// tip is within print.standoff of the layer's height, else it falls and is lost. A tip slower
// than the reference lays a thicker bead there (over-extrusion), a faster one a thinner bead.
//
// Deposition metrics (evaluate_deposition): the laid bead is sampled every millimetre of its
// length; each sample's error is its distance to the nearest designed extruding segment of its
// layer (3-D: height errors count). Coverage is the share of designed extrusion length, sampled
// every millimetre, with a bead sample of its layer within coverage_radius. The linear density
// error is sum |m - lambda L| / sum lambda L over the bead's steps (m laid, L the tip's path, lambda
// the design's kg per metre where the reference was): 0 when the tip moves as the reference.
//
// A print (PrintJob::fly): the vehicle starts at rest with the tip on the reference's first point
// and the reservoir full, in the disturbances of print.stage (its wind, gusts and noise), on a
// plant drawn from sim.plant; it is the environment's printing task (EnvModel::step with the
// part, a stage's print_task) with the bead recorded. Each step the controller gets the
// observation: the level body's target as the target (d = reference - offset - body position:
// zero on track when level; the controller accounts for its tilt itself), the reference's
// velocity and where it will be
// (env.observe_reference, required); the print runs the reference's duration and ends early on a crash (the
// tip driven more than print.standoff into the build plate, the body under task.crash_height, the tip farther than
// task.max_distance from the reference, or a non-finite state). The part stands on a plate at
// print.plate_height: the toolpath's z = 0 is there.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "skyforge/config/config.pb.h"
#include "skyforge/sim/env.h"
#include "skyforge/sim/pid.h"
#include "skyforge/sim/print_task.h"
#include "skyforge/sim/reference.h"
#include "skyforge/sim/toolpath.h"

namespace skyforge::sim {

// Distance from p to the segment [a, b].
double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b);

// Material laid over one step, along the tip's path from a to b.
struct BeadSegment {
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();
  double mass = 0.0;            // kg
  double design_kg_per_m = 0.0; // lambda where the reference was
  int layer = 0;
  double t = 0.0;               // s, the step's end
};

struct DepositionOptions {
  double sample_step = 0.001;     // m
  double coverage_radius = 0.01;  // m
};

struct LayerDeposition {
  int layer = 0;
  double z = 0.0;
  double design_length = 0.0, bead_length = 0.0;  // m
  double mean_error = 0.0, p95_error = 0.0, max_error = 0.0;  // m
  double coverage = 0.0;
  int samples = 0;
};

struct DepositionReport {
  double mean_error = 0.0, p95_error = 0.0, max_error = 0.0;  // m, over every bead sample
  double coverage = 0.0;               // of the whole design
  double linear_density_error = 0.0;   // mean relative over/under-extrusion (above)
  double linear_density_bias = 0.0;    // (sum m - sum lambda L) / sum lambda L
  double design_length = 0.0, bead_length = 0.0, laid_kg = 0.0;
  int samples = 0;
  std::vector<LayerDeposition> layers;  // one per design layer
};

DepositionReport evaluate_deposition(const Toolpath& design, const std::vector<BeadSegment>& bead,
                                     const DepositionOptions& options = {});


// A controller of the printing task: the raw observation (env.observe_reference: the target is
// the level body's for the tip's reference point, with the reference's velocity and look-ahead)
// to a normalised action. The PIDs (sim/pid.h) and a trained policy both fly from the observation alone.
using PrintPolicy = std::function<std::array<float, kActionDim>(std::span<const float> raw_obs)>;

// One control step of a print (trace.csv).
struct PrintStep {
  double t = 0.0;
  Vec3 body = Vec3::Zero(), tip = Vec3::Zero(), reference = Vec3::Zero();
  double tip_speed = 0.0, reference_speed = 0.0;
  double fed_kg = 0.0, laid_kg = 0.0, payload_kg = 0.0;
  int layer = -1;
  bool extruding = false;
};

enum class PrintEnd { kDone, kCrash };

struct PrintResult {
  std::vector<PrintStep> steps;
  std::vector<BeadSegment> bead;
  DepositionReport deposition;
  PrintEnd end = PrintEnd::kDone;
  int layers = 0, layers_completed = 0;
  double print_time_s = 0.0;
  double fed_kg = 0.0, laid_kg = 0.0, lost_kg = 0.0, payload_left_kg = 0.0;
  double max_tracking_error = 0.0;  // m, tip to reference
  double mean_tracking_error = 0.0; // m, over the extruding steps
};

class PrintJob {
 public:
  // `model` must outlive the job; the path is copied onto the build plate (print.plate_height).
  // Throws ReferenceError for a path with no extrusion, or a config that does not observe the
  // reference (env.observe_reference).
  PrintJob(const EnvModel& model, const Toolpath& path);
  const Reference& reference() const { return episode_->reference; }
  // The design in the world: the toolpath raised onto the plate.
  const Toolpath& path() const { return episode_->path; }
  double kg_per_e() const { return episode_->kg_per_e; }
  int stage() const { return stage_; }
  // Flies the whole part with `policy` (reset before each print by the caller): the
  // environment's printing task (EnvModel::step with this part), with the bead recorded.
  PrintResult fly(const PrintPolicy& policy, std::uint64_t seed) const;

 private:
  const EnvModel& model_;
  std::shared_ptr<const PrintEpisode> episode_;
  int stage_;
};

}  // namespace skyforge::sim
