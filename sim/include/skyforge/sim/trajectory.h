// CSV trajectory output: one row per sample time with the full physical state.
#pragma once

#include <array>
#include <ostream>

#include "skyforge/sim/env.h"

namespace skyforge::sim {

class TrajectoryWriter {
 public:
  // Writes the header line to `out` (which must outlive the writer).
  explicit TrajectoryWriter(std::ostream& out);
  // One row for the current state of episode `episode`; `reward` is the last step's reward
  // (0 at reset), `action` the last normalised action.
  void write(int episode, const EnvState& s, double reward);

  static const char* header();

 private:
  std::ostream& out_;
};

}  // namespace skyforge::sim
