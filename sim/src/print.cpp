#include "skyforge/sim/print.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

namespace skyforge::sim {
namespace {

// Evenly spaced points along [a, b], at most `step` apart, b excluded (a alone for a point).
template <class F>
void sample_segment(const Vec3& a, const Vec3& b, double step, F&& f) {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / step - 1e-9)));
  for (int j = 0; j < n; ++j) f(a + (b - a) * (static_cast<double>(j) / n));
}

// Points of one layer bucketed in the x-y plane by cells of `cell` metres: the points within
// `cell` of a query are in its cell or the eight around it.
class PointGrid {
 public:
  explicit PointGrid(double cell) : cell_(cell) {}
  void add(const Vec3& p) { cells_[key(cell_of(p.x()), cell_of(p.y()))].push_back(p); }
  bool any_within(const Vec3& q, double r) const {
    const long cx = cell_of(q.x()), cy = cell_of(q.y());
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy) {
        auto it = cells_.find(key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (const Vec3& p : it->second)
          if ((p - q).squaredNorm() <= r * r) return true;
      }
    return false;
  }

 private:
  long cell_of(double x) const { return static_cast<long>(std::floor(x / cell_)); }
  static long long key(long x, long y) { return (static_cast<long long>(x) << 32) ^ (static_cast<long long>(y) & 0xffffffffLL); }
  double cell_;
  std::unordered_map<long long, std::vector<Vec3>> cells_;
};

double percentile95(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t k = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// A world vector in the observation's frame (the held heading's, or the world's).
Vec3 to_observation_frame(const EnvModel& model, const EnvState& s, const Vec3& w) {
  if (model.flight().frame != SKYFORGE_FC_HEADING) return w;
  const double c = std::cos(s.flight.yaw_setpoint), sn = std::sin(s.flight.yaw_setpoint);
  return {c * w.x() + sn * w.y(), -sn * w.x() + c * w.y(), w.z()};
}

int stage_named(const config::Experiment& cfg, const std::string& name) {
  if (name.empty()) return static_cast<int>(cfg.curriculum().start_stage());
  for (int i = 0; i < cfg.curriculum().stage_size(); ++i)
    if (cfg.curriculum().stage(i).name() == name) return i;
  throw ReferenceError("print.stage: no curriculum stage is named '" + name + "'");
}

}  // namespace

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double u = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + u * ab)).norm();
}

DepositionReport evaluate_deposition(const Toolpath& design, const std::vector<BeadSegment>& bead,
                                     const DepositionOptions& o) {
  DepositionReport r;
  const int n_layers = static_cast<int>(design.layers.size());
  std::vector<std::vector<const ToolpathSegment*>> designed(static_cast<std::size_t>(n_layers));
  for (const auto& s : design.segments)
    if (s.extruding && s.layer >= 0 && s.layer < n_layers) designed[static_cast<std::size_t>(s.layer)].push_back(&s);
  std::vector<std::vector<double>> errors(static_cast<std::size_t>(n_layers));
  std::vector<PointGrid> grids(static_cast<std::size_t>(n_layers), PointGrid(o.coverage_radius));
  std::vector<double> bead_length(static_cast<std::size_t>(n_layers), 0.0);
  double density_abs = 0.0, density_signed = 0.0, designed_mass = 0.0;
  for (const BeadSegment& b : bead) {
    const double len = (b.b - b.a).norm();
    const double want = b.design_kg_per_m * len;
    density_abs += std::fabs(b.mass - want);
    density_signed += b.mass - want;
    designed_mass += want;
    r.laid_kg += b.mass;
    r.bead_length += len;
    if (b.layer < 0 || b.layer >= n_layers) continue;
    const auto L = static_cast<std::size_t>(b.layer);
    bead_length[L] += len;
    const auto& segs = designed[L];
    sample_segment(b.a, b.b, o.sample_step, [&](const Vec3& p) {
      double d = std::numeric_limits<double>::infinity();
      for (const auto* s : segs) d = std::min(d, point_segment_distance(p, s->start, s->end));
      errors[L].push_back(d);
      grids[L].add(p);
    });
  }
  if (designed_mass > 0) {
    r.linear_density_error = density_abs / designed_mass;
    r.linear_density_bias = density_signed / designed_mass;
  }
  std::vector<double> all;
  double covered_total = 0.0;
  for (int l = 0; l < n_layers; ++l) {
    const auto L = static_cast<std::size_t>(l);
    LayerDeposition ld;
    ld.layer = l;
    ld.z = design.layers[L].z;
    ld.bead_length = bead_length[L];
    ld.samples = static_cast<int>(errors[L].size());
    double covered = 0.0;
    for (const auto* s : designed[L]) {
      const double len = s->length();
      ld.design_length += len;
      const int n = std::max(1, static_cast<int>(std::ceil(len / o.sample_step - 1e-9)));
      const double piece = len / n;
      for (int j = 0; j < n; ++j) {
        const Vec3 q = s->start + (s->end - s->start) * ((j + 0.5) / n);  // each millimetre by its middle
        if (grids[L].any_within(q, o.coverage_radius)) covered += piece;
      }
    }
    ld.coverage = ld.design_length > 0 ? covered / ld.design_length : 0.0;
    if (!errors[L].empty()) {
      double sum = 0.0;
      for (double e : errors[L]) {
        sum += e;
        ld.max_error = std::max(ld.max_error, e);
      }
      ld.mean_error = sum / static_cast<double>(errors[L].size());
      ld.p95_error = percentile95(errors[L]);
      all.insert(all.end(), errors[L].begin(), errors[L].end());
    }
    covered_total += covered;
    r.design_length += ld.design_length;
    r.layers.push_back(ld);
  }
  r.samples = static_cast<int>(all.size());
  r.coverage = r.design_length > 0 ? covered_total / r.design_length : 0.0;
  if (!all.empty()) {
    double sum = 0.0;
    for (double e : all) {
      sum += e;
      r.max_error = std::max(r.max_error, e);
    }
    r.mean_error = sum / static_cast<double>(all.size());
    r.p95_error = percentile95(std::move(all));
  }
  return r;
}

ReferenceLimits reference_limits(const config::Print& p) {
  ReferenceLimits l;
  l.print_speed = p.print_speed();
  l.min_print_speed = p.min_print_speed();
  l.max_print_speed = p.max_print_speed();
  l.travel_speed = p.travel_speed();
  l.climb_speed = p.climb_speed();
  l.max_accel = p.max_accel();
  l.max_jerk = p.max_jerk();
  l.junction_deviation = p.junction_deviation();
  l.approach_height = p.approach_height();
  l.start_hold = p.start_hold();
  return l;
}

PidPrintController::PidPrintController(const config::Pid& gains, const EnvModel& model)
    : model_(model),
      pid_(gains, model),
      dx_(model.obs_index(kObsDx)),
      obs_(static_cast<std::size_t>(model.obs_dim())) {}

// The body's reference is the tip's moved back by the offset at the attitude the reference's
// acceleration needs (the thrust axis along a_ref + g, at the observation frame's heading): a
// feed-forward, so the measured tilt does not feed back through the lever arm.
std::array<float, kActionDim> PidPrintController::act(std::span<const float> raw_obs, const PrintTracking& tracking) {
  std::copy(raw_obs.begin(), raw_obs.begin() + model_.obs_dim(), obs_.begin());
  const Vec3 f = tracking.feedforward.acceleration + Vec3(0, 0, model_.config().sim().gravity());
  double roll = 0.0, pitch = 0.0;
  skyforge_fc_attitude_for(f.data(), 0.0, &roll, &pitch);
  const Vec3 tip_from_body = quat_from_euler(roll, pitch, 0.0) * tracking.nozzle_offset;
  for (int k = 0; k < 3; ++k)
    obs_[static_cast<std::size_t>(dx_ + k)] = static_cast<float>(raw_obs[static_cast<std::size_t>(dx_ + k)] - tip_from_body[k]);
  return pid_.act(obs_, &tracking.feedforward);
}

Toolpath raised(const Toolpath& path, double dz) {
  Toolpath out = path;
  const Vec3 up(0, 0, dz);
  for (auto& s : out.segments) {
    s.start += up;
    s.end += up;
  }
  for (auto& l : out.layers) l.z += dz;
  for (Bounds* b : {&out.bounds, &out.extrude_bounds})
    if (!b->empty) {
      b->min += up;
      b->max += up;
    }
  return out;
}

PrintJob::PrintJob(const EnvModel& model, const Toolpath& path)
    : model_(model),
      path_(raised(path, model.config().print().plate_height())),
      reference_(path_, reference_limits(model.config().print())),
      offset_(model.config().print().nozzle_offset().x(), model.config().print().nozzle_offset().y(),
              model.config().print().nozzle_offset().z()),
      kg_per_e_(reference_.extruded_e() > 0 ? model.config().print().material() / reference_.extruded_e() : 0.0),
      stage_(stage_named(model.config(), model.config().print().stage())) {
  if (!(reference_.extruded_e() > 0))
    throw ReferenceError("print: the toolpath's extruding moves carry no E (the slicer's extrusion amounts)");
}

PrintResult PrintJob::fly(const PrintPolicy& policy, std::uint64_t seed) const {
  const config::Experiment& cfg = model_.config();
  const config::Print& pc = cfg.print();
  const auto& task = cfg.env().task();
  const double dt = model_.dt();
  Rng rng(seed);
  PrintResult out;
  out.layers = static_cast<int>(path_.layers.size());

  ReferenceSample ref = reference_.at(0.0);
  ResetOptions opt;
  opt.test_mode = true;
  opt.start = ref.position - offset_;  // level, the tip on the reference's first point
  opt.waypoints = {ref.position};
  opt.payload = pc.material();
  EnvState s;
  model_.reset(stage_, opt, s, rng);
  s.cond.extrude = false;  // the extruder below feeds the material
  std::vector<float> obs(static_cast<std::size_t>(model_.obs_dim()));
  model_.observe(s, rng, obs);
  PrintTracking tracking;
  tracking.nozzle_offset = offset_;

  Vec3 tip_prev = nozzle_tip(s.vehicle.position, s.vehicle.attitude, offset_);
  const int steps = static_cast<int>(std::ceil(reference_.duration() / dt - 1e-9));
  int layer_now = ref.layer;
  double error_sum = 0.0;
  int error_steps = 0;
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    tracking.feedforward.velocity = to_observation_frame(model_, s, ref.velocity);
    tracking.feedforward.acceleration = to_observation_frame(model_, s, ref.acceleration);
    const auto action = policy(obs, tracking);
    const ReferenceSample next = reference_.at(t + dt);
    // E grows only along extruding segments: what the reference passes over the step is fed.
    const double fed = kg_per_e_ * std::max(0.0, next.extruded_e - ref.extruded_e);
    const double payload_before = s.payload;
    model_.fly(action, s, rng, fed);
    const double left_kg = payload_before - s.payload;  // what actually left (the reservoir may run dry)
    const Vec3 tip = nozzle_tip(s.vehicle.position, s.vehicle.attitude, offset_);

    PrintStep st;
    st.t = t + dt;
    st.body = s.vehicle.position;
    st.tip = tip;
    st.reference = next.position;
    st.tip_speed = (tip - tip_prev).norm() / dt;
    st.reference_speed = next.speed;
    st.fed_kg = left_kg;
    st.payload_kg = s.payload;
    st.layer = ref.layer;
    st.extruding = ref.extruding;
    out.fed_kg += left_kg;
    if (left_kg > 0) {
      const double layer_z = ref.layer >= 0 ? path_.layers[static_cast<std::size_t>(ref.layer)].z : tip.z();
      if (std::fabs(tip.z() - layer_z) <= pc.standoff()) {
        BeadSegment b;
        b.a = tip_prev;
        b.b = tip;
        b.mass = left_kg;
        b.design_kg_per_m = kg_per_e_ * std::max(ref.e_per_m, next.e_per_m);  // a step into a run: its own
        b.layer = ref.layer;
        b.t = st.t;
        out.bead.push_back(b);
        st.laid_kg = left_kg;
        out.laid_kg += left_kg;
      } else {
        out.lost_kg += left_kg;
      }
    }
    const double err = (tip - next.position).norm();
    out.max_tracking_error = std::max(out.max_tracking_error, err);
    if (ref.extruding) {
      error_sum += err;
      ++error_steps;
    }
    out.steps.push_back(st);
    tip_prev = tip;
    // Layers behind the reference are done.
    if (next.layer > layer_now) {
      out.layers_completed += next.layer - layer_now;
      layer_now = next.layer;
    }
    ref = next;
    out.print_time_s = st.t;
    const bool crashed = !s.vehicle.position.allFinite() || s.vehicle.position.z() < task.crash_height() ||
                         tip.z() < pc.plate_height() - pc.standoff() || err > task.max_distance();
    if (crashed) {
      out.end = PrintEnd::kCrash;
      break;
    }
    s.cond.waypoints[0] = next.position;  // the tip's reference point for the next observation
    model_.observe(s, rng, obs);
  }
  if (out.end == PrintEnd::kDone) out.layers_completed = out.layers;
  out.payload_left_kg = s.payload;
  out.mean_tracking_error = error_steps > 0 ? error_sum / error_steps : 0.0;
  DepositionOptions dopt;
  dopt.coverage_radius = pc.coverage_radius();
  out.deposition = evaluate_deposition(path_, out.bead, dopt);
  return out;
}

}  // namespace skyforge::sim
