// The paper's vehicle: MATLAB UAV Toolbox multirotor guidance-model behaviour.
//   roll_ddot  = kp (roll_c - roll) - kd roll_dot        (same for pitch)
//   yaw_ddot   = kp_yaw (yaw_rate_c - yaw_dot)
//   thrust_dot = kp_T (thrust_c - thrust),  thrust_c clamped to [0, max_thrust]
//   m a        = thrust R(roll, pitch, yaw) e_z - m g e_z + drag + external
// The inner loops are linear with constant commands over a step, so they are propagated
// exactly (precomputed matrix exponentials): their time constants (0.26 ms for thrust) are far
// below any explicit integrator's stability limit at useful step sizes. The translational
// dynamics are integrated with RK4 over the substeps, sampling the exact attitude solution at
// the RK4 stage times; the thrust transient (its lag is shorter than a substep, so sampling it
// would misjudge it) is integrated in closed form and added to the RK4 increments.
#pragma once

#include <Eigen/Core>

#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

class GuidanceModel final : public VehicleModel {
 public:
  explicit GuidanceModel(const config::Sim& cfg);
  void reset(const Vec3& position, double yaw, double mass, VehicleState& s) const override;
  // Of a StepInputs::plant it takes the thrust scale (the thrust the loop reaches is that times
  // the command) and the mass (in StepInputs::mass); the rest is the rotor model's.
  void step(const AttitudeCommand& cmd, const StepInputs& in, VehicleState& s,
            const StepProbe& probe = {}) const override;
  std::string_view name() const override { return "guidance"; }
  double dt() const override { return dt_; }
  int substeps() const override { return substeps_; }
  double max_thrust() const override { return max_thrust_; }

 private:
  // Exact propagators over h and h/2 for the (error, error_rate) PD systems and scalar lags.
  struct Propagators {
    double t;               // the interval these propagate over
    Eigen::Matrix2d roll, pitch;
    double yaw_rate_decay;  // exp(-kp_yaw t)
    double yaw_gain;        // (1 - exp(-kp_yaw t)) / kp_yaw: yaw change per unit rate error
    double thrust_decay;    // exp(-kp_T t)
  };
  static Propagators make(const config::GuidanceModel& g, double t);

  config::Airframe airframe_;
  double dt_;
  int substeps_;
  double h_;
  double gravity_;
  double max_thrust_;
  Propagators full_, half_;
};

}  // namespace skyforge::sim
