#include "skyforge/sim/reference.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace skyforge::sim {
namespace {

using Eigen::Vector3d;

void check_limits(const ReferenceLimits& l) {
  auto positive = [](double v, const char* what) {
    if (!(v > 0) || !std::isfinite(v)) throw ReferenceError(std::string("reference: ") + what + " must be > 0");
  };
  positive(l.print_speed, "print_speed");
  positive(l.min_print_speed, "min_print_speed");
  positive(l.max_print_speed, "max_print_speed");
  positive(l.travel_speed, "travel_speed");
  positive(l.climb_speed, "climb_speed");
  positive(l.max_accel, "max_accel");
  positive(l.max_jerk, "max_jerk");
  positive(l.junction_deviation, "junction_deviation");
  positive(l.time_step, "time_step");
  positive(l.arc_step, "arc_step");
  if (l.min_print_speed > l.max_print_speed) throw ReferenceError("reference: min_print_speed must be <= max_print_speed");
  if (!(l.approach_height >= 0) || !std::isfinite(l.approach_height)) throw ReferenceError("reference: approach_height must be >= 0");
  if (!(l.start_hold >= 0) || !std::isfinite(l.start_hold)) throw ReferenceError("reference: start_hold must be >= 0");
}

// The moving-average window in samples: jerk <= 2 a / (W dt) <= max_jerk.
int smoothing_window(const ReferenceLimits& l) {
  return std::max(1, static_cast<int>(std::ceil(2.0 * l.max_accel / (l.max_jerk * l.time_step) - 1e-9)));
}

}  // namespace

double Reference::corner_speed(const Vector3d& u, const Vector3d& w, double accel, double deviation) {
  const double cos_theta = std::clamp(-u.dot(w), -1.0, 1.0);  // theta: between -u and w
  const double sin_half = std::sqrt(0.5 * (1.0 - cos_theta));
  if (sin_half >= 1.0 - 1e-12) return std::numeric_limits<double>::infinity();
  return std::sqrt(accel * deviation * sin_half / (1.0 - sin_half));
}

Reference::Reference(const Toolpath& path, const ReferenceLimits& limits) : limits_(limits) {
  check_limits(limits_);
  int first = -1, last = -1;
  for (int i = 0; i < static_cast<int>(path.segments.size()); ++i)
    if (path.segments[static_cast<std::size_t>(i)].extruding) {
      if (first < 0) first = i;
      last = i;
    }
  if (first < 0) throw ReferenceError("reference: the toolpath has no extruding segment");
  std::vector<ToolpathSegment> segments;
  if (limits_.approach_height > 0) {
    ToolpathSegment down;
    down.end = path.segments[static_cast<std::size_t>(first)].start;
    down.start = down.end + Vector3d(0, 0, limits_.approach_height);
    down.layer = path.segments[static_cast<std::size_t>(first)].layer;
    down.line = path.segments[static_cast<std::size_t>(first)].line;
    segments.push_back(down);
  }
  segments.insert(segments.end(), path.segments.begin() + first, path.segments.begin() + last + 1);
  for (int i = 0; i < static_cast<int>(segments.size()); ++i) {
    const ToolpathSegment& ts = segments[static_cast<std::size_t>(i)];
    const double len = ts.length();
    if (!(len > 0)) continue;
    if (runs_.empty() || runs_.back().extruding != ts.extruding) {
      Run r;
      r.extruding = ts.extruding;
      runs_.push_back(std::move(r));
    }
    Run& run = runs_.back();
    Seg s;
    s.a = ts.start;
    s.b = ts.end;
    s.dir = (ts.end - ts.start) / len;
    s.s0 = run.length;
    s.length = len;
    s.index = limits_.approach_height > 0 ? (i == 0 ? -1 : first + i - 1) : first + i;
    s.layer = ts.layer;
    s.e_per_m = ts.extruding ? ts.e_per_m : 0.0;
    s.e0 = run.e;
    run.e += s.e_per_m * len;
    double v = 0.0;
    if (ts.extruding) {
      v = ts.speed > 0 ? ts.speed : limits_.print_speed;
      const double clamped = std::clamp(v, limits_.min_print_speed, limits_.max_print_speed);
      if (clamped != v) ++clamped_;
      v = clamped;
    } else {
      v = ts.speed > 0 ? std::min(ts.speed, limits_.travel_speed) : limits_.travel_speed;
    }
    if (std::fabs(s.dir.z()) > 1e-9) v = std::min(v, limits_.climb_speed / std::fabs(s.dir.z()));
    s.speed_limit = v;
    run.segs.push_back(s);
    run.length += len;
  }
  double t = 0.0, s_total = 0.0, e_total = 0.0, e_units = 0.0;
  for (Run& run : runs_) {
    plan(run);
    run.t0 = t;
    run.s_offset = s_total;
    run.extruded_offset = e_total;
    run.e_offset = e_units;
    e_units += run.e;
    t += static_cast<double>(run.s.size() - 1) * limits_.time_step;
    s_total += run.length;
    if (run.extruding) e_total += run.length;
  }
  hold_ = limits_.start_hold;
  duration_ = t + hold_;
  length_ = s_total;
  extrude_length_ = e_total;
  extruded_e_ = e_units;
}

// The run's speed profile: the fastest under the segment and corner bounds and max_accel over
// the arc-length grid, resampled in time and averaged over the jerk window (header).
void Reference::plan(Run& run) const {
  const double a = limits_.max_accel;
  const int window = smoothing_window(limits_);
  const double tau = window * limits_.time_step;
  const double reserve = a * tau / 4.0;
  // Arc-length grid: every segment in equal pieces of at most arc_step (at least two pieces in
  // the run, so that a run starting and ending at rest moves).
  std::vector<double> s{0.0}, vmax{0.0};
  for (std::size_t k = 0; k < run.segs.size(); ++k) {
    const Seg& sg = run.segs[k];
    int pieces = std::max(1, static_cast<int>(std::ceil(sg.length / limits_.arc_step)));
    if (run.segs.size() == 1) pieces = std::max(pieces, 2);
    for (int i = 1; i <= pieces; ++i) {
      s.push_back(sg.s0 + sg.length * i / pieces);
      double lim = sg.speed_limit;
      if (i == pieces && k + 1 < run.segs.size()) {
        const Seg& next = run.segs[k + 1];
        lim = std::min(lim, next.speed_limit);
        const double c = corner_speed(sg.dir, next.dir, a, limits_.junction_deviation);
        if (std::isfinite(c)) lim = std::min(lim, std::max(0.0, c - reserve));
      }
      vmax.push_back(lim);
    }
  }
  const std::size_t n = s.size();
  vmax.front() = 0.0;
  vmax.back() = 0.0;
  std::vector<double> v = vmax;
  for (std::size_t i = 1; i < n; ++i) v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2.0 * a * (s[i] - s[i - 1])));
  for (std::size_t i = n - 1; i-- > 0;) v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2.0 * a * (s[i + 1] - s[i])));
  // Time at each grid point (exact for constant acceleration between them).
  std::vector<double> tg(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) tg[i] = tg[i - 1] + 2.0 * (s[i] - s[i - 1]) / (v[i - 1] + v[i]);
  const double t_end = tg[n - 1];
  // The speed on the uniform time grid, then averaged over the window (zero outside the run),
  // then integrated; the integral is scaled onto the run's length (a discretisation error of
  // well under a part in a thousand).
  const double dt = limits_.time_step;
  const auto steps = static_cast<std::size_t>(std::ceil(t_end / dt));
  std::vector<double> vt(steps + 1, 0.0);
  for (std::size_t k = 0, i = 0; k <= steps; ++k) {
    const double tk = std::min(static_cast<double>(k) * dt, t_end);
    while (i + 2 < n && tg[i + 1] <= tk) ++i;
    const double span = tg[i + 1] - tg[i];
    const double f = span > 0 ? std::clamp((tk - tg[i]) / span, 0.0, 1.0) : 1.0;
    vt[k] = v[i] + f * (v[i + 1] - v[i]);
  }
  vt.back() = 0.0;
  const std::size_t pad = static_cast<std::size_t>(window);  // the average reaches this far
  const std::size_t m = vt.size() + pad;
  std::vector<double> prefix(vt.size() + 1, 0.0);
  for (std::size_t k = 0; k < vt.size(); ++k) prefix[k + 1] = prefix[k] + vt[k];
  auto vt_sum = [&](long lo, long hi) {  // sum of vt over [lo, hi), zero outside
    lo = std::clamp(lo, 0L, static_cast<long>(vt.size()));
    hi = std::clamp(hi, 0L, static_cast<long>(vt.size()));
    return hi > lo ? prefix[static_cast<std::size_t>(hi)] - prefix[static_cast<std::size_t>(lo)] : 0.0;
  };
  run.v.assign(m, 0.0);
  for (std::size_t k = 0; k < m; ++k) {
    const long hi = static_cast<long>(k) + 1, lo = hi - window;  // smoothed v[k] = mean of vt[k-W+1 .. k]
    run.v[k] = vt_sum(lo, hi) / window;
  }
  run.s.assign(m, 0.0);
  for (std::size_t k = 1; k < m; ++k) run.s[k] = run.s[k - 1] + 0.5 * (run.v[k - 1] + run.v[k]) * dt;
  const double scale = run.s.back() > 0 ? run.length / run.s.back() : 1.0;
  for (std::size_t k = 0; k < m; ++k) {
    run.s[k] *= scale;
    run.v[k] *= scale;
  }
  run.a.assign(m, 0.0);
  for (std::size_t k = 0; k + 1 < m; ++k) run.a[k] = (run.v[k + 1] - run.v[k]) / dt;
}

ReferenceSample Reference::at(double t) const {
  t = std::clamp(t - hold_, 0.0, duration_ - hold_);  // the hold: the first point, at rest
  // The last run starting at or before t (the first starts at 0), and in it the last segment
  // starting at or before s (the first starts at 0).
  const Run& run = *std::prev(std::upper_bound(runs_.begin() + 1, runs_.end(), t, [](double x, const Run& r) { return x < r.t0; }));
  const double dt = limits_.time_step;
  const double u = (t - run.t0) / dt;
  const std::size_t last = run.s.size() - 1;
  const std::size_t k = std::min(static_cast<std::size_t>(std::max(0.0, std::floor(u))), last > 0 ? last - 1 : 0);
  const double f = last > 0 ? std::clamp(u - static_cast<double>(k), 0.0, 1.0) : 0.0;
  const double s = run.s[k] + f * (run.s[std::min(k + 1, last)] - run.s[k]);
  const double v = run.v[k] + f * (run.v[std::min(k + 1, last)] - run.v[k]);
  const Seg& sg = *std::prev(std::upper_bound(run.segs.begin() + 1, run.segs.end(), s, [](double x, const Seg& g) { return x < g.s0; }));
  const double along = std::clamp(s - sg.s0, 0.0, sg.length);
  ReferenceSample out;
  out.position = sg.a + along * sg.dir;
  out.speed = v;
  out.velocity = v * sg.dir;
  out.tangential_acceleration = run.a[k];
  out.arc_length = run.s_offset + s;
  out.extruded_length = run.extruded_offset + (run.extruding ? s : 0.0);
  out.extruded_e = run.e_offset + sg.e0 + sg.e_per_m * along;
  out.e_per_m = sg.e_per_m;
  out.extruding = run.extruding;
  out.segment = sg.index;
  out.layer = sg.layer;
  return out;
}

}  // namespace skyforge::sim
