#include "skyforge/common/stats.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace skyforge::stats {

double mean(std::span<const double> v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double stddev(std::span<const double> v) {
  if (v.empty()) return 0.0;
  const double m = mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

double percentile(std::span<const double> v, double q) {
  if (v.empty()) return 0.0;
  if (std::isnan(q)) return q;
  std::vector<double> s(v.begin(), v.end());
  // NaNs last (std::sort needs a strict weak order; `<` alone is not one with NaNs).
  std::sort(s.begin(), s.end(), [](double a, double b) { return a < b || (!std::isnan(a) && std::isnan(b)); });
  const double h = static_cast<double>(s.size() - 1) * std::clamp(q, 0.0, 1.0);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, s.size() - 1);
  const double frac = h - static_cast<double>(lo);
  return frac == 0.0 ? s[lo] : s[lo] + frac * (s[hi] - s[lo]);
}

double median(std::span<const double> v) { return percentile(v, 0.5); }

}  // namespace skyforge::stats
