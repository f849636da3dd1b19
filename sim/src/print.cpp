#include "skyforge/sim/print.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "skyforge/common/stats.h"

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
      ld.p95_error = stats::percentile(errors[L], 0.95);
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
    r.p95_error = stats::percentile(all, 0.95);
  }
  return r;
}

PrintJob::PrintJob(const EnvModel& model, const Toolpath& path)
    : model_(model),
      episode_(part_episode(path, model.config().print())),
      stage_(print_stage(model.config())) {
  if (!model.flight().observe_reference)
    throw ReferenceError("print: the config does not observe the moving reference (env.observe_reference: true, as "
                         "deploy/configs/print.pbtxt does)");
}

PrintResult PrintJob::fly(const PrintPolicy& policy, std::uint64_t seed) const {
  const config::Print& pc = model_.config().print();
  const Toolpath& design = episode_->path;
  const Reference& reference = episode_->reference;
  Rng rng(seed);
  PrintResult out;
  out.layers = static_cast<int>(design.layers.size());

  ResetOptions opt;
  opt.test_mode = true;
  opt.print = episode_;
  opt.payload = pc.material();
  EnvState s;
  model_.reset(stage_, opt, s, rng);
  std::vector<float> obs(static_cast<std::size_t>(model_.obs_dim()));
  model_.observe(s, rng, obs);
  Vec3 tip_prev = nozzle_tip(s.vehicle.position, s.vehicle.attitude, episode_->offset);
  ReferenceSample ref = reference.at(0.0);
  int layer_now = ref.layer;
  for (;;) {
    const auto action = policy(obs);
    const double payload_before = s.payload;
    const StepResult res = model_.step(action, s, rng);
    const ReferenceSample next = reference.at(s.time);
    const double left_kg = payload_before - s.payload;  // what the extruder fed (the reservoir may run dry)
    const Vec3 tip = nozzle_tip(s.vehicle.position, s.vehicle.attitude, episode_->offset);

    PrintStep st;
    st.t = s.time;
    st.body = s.vehicle.position;
    st.tip = tip;
    st.reference = next.position;
    st.tip_speed = (tip - tip_prev).norm() / model_.dt();
    st.reference_speed = next.speed;
    st.fed_kg = left_kg;
    st.payload_kg = s.payload;
    st.layer = ref.layer;
    st.extruding = ref.extruding;
    out.fed_kg += left_kg;
    if (left_kg > 0) {
      if (lays_bead(*episode_, ref.layer, tip, pc.standoff())) {
        BeadSegment b;
        b.a = tip_prev;
        b.b = tip;
        b.mass = left_kg;
        b.design_kg_per_m = episode_->kg_per_e * std::max(ref.e_per_m, next.e_per_m);  // a step into a run: its own
        b.layer = ref.layer;
        b.t = st.t;
        out.bead.push_back(b);
        st.laid_kg = left_kg;
        out.laid_kg += left_kg;
      } else {
        out.lost_kg += left_kg;
      }
    }
    out.max_tracking_error = std::max(out.max_tracking_error, res.distance);
    out.steps.push_back(st);
    tip_prev = tip;
    if (next.layer > layer_now) {  // layers behind the reference are done
      out.layers_completed += next.layer - layer_now;
      layer_now = next.layer;
    }
    ref = next;
    out.print_time_s = s.time;
    if (res.done()) {
      out.end = res.end == EpisodeEnd::kCrash || res.end == EpisodeEnd::kOutOfRange ? PrintEnd::kCrash : PrintEnd::kDone;
      break;
    }
    model_.observe(s, rng, obs);
  }
  if (out.end == PrintEnd::kDone) out.layers_completed = out.layers;
  out.payload_left_kg = s.payload;
  out.mean_tracking_error = s.track_steps > 0 ? s.track_sum / s.track_steps : 0.0;
  DepositionOptions dopt;
  dopt.coverage_radius = pc.coverage_radius();
  out.deposition = evaluate_deposition(design, out.bead, dopt);
  return out;
}

}  // namespace skyforge::sim
