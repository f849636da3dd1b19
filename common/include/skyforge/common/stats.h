// Summary statistics of a sample, the one place they are computed (evaluation metrics, latency
// percentiles, tool summaries).
//
// Conventions:
//   - std is the population standard deviation (1/N), as the paper's tables report it.
//   - percentile(v, q), q in [0, 1], interpolates linearly between the closest ranks: with the
//     sorted values x_0 <= ... <= x_{n-1} and h = (n - 1) q, it is x_floor(h) + (h - floor(h))
//     (x_floor(h)+1 - x_floor(h)). This is numpy's default (method "linear", Hyndman and Fan
//     type 7): percentile(v, 0) is the minimum, percentile(v, 1) the maximum, and median(v) =
//     percentile(v, 0.5) is the middle value, or the mean of the two middle ones.
//   - An empty sample gives 0 (every caller reports 0 for "no data").
//   - NaNs are not filtered: they propagate into mean and std; percentile orders them last.
#pragma once

#include <span>

namespace skyforge::stats {

double mean(std::span<const double> v);
double stddev(std::span<const double> v);  // population (1/N)
double percentile(std::span<const double> v, double q);  // q in [0, 1] (clamped; NaN gives NaN)
double median(std::span<const double> v);

}  // namespace skyforge::stats
