// The paper's MDP over a vehicle model: waypoint navigation with curriculum stages, material
// deposition (mass change and reaction force), wind and uniform measurement noise.
//
// Observation (raw, before normalisation): 13 values, or 10 without accelerations, then the
// previous action (3) when env.observe_last_action, then the fine-scale position error (3) when
// env.observe_fine_error:
//   [a_x, a_y, a_z, dx, dy, dz, v_x, v_y, v_z, roll, pitch, yaw, z, (a_roll, a_pitch, a_thrust),
//    (tanh(dx / s), tanh(dy / s), tanh(dz / s))]
// a: world kinematic acceleration; d = p_target - p (points at the target); v: world velocity;
// roll, pitch, yaw: ZYX Euler angles; z: height; a_*: the previous normalised action. Noise is
// uniform in [-w, w] per measured quantity (acceleration, position, velocity, attitude; dx and
// z share the position noise), measurement only: it never enters the dynamics.
// Action: 3 numbers in [-1, 1] -> roll, pitch bounded by max_tilt_command (per axis, or the
// pair to a disc: env.tilt_limit), thrust in [0, max_thrust_command]; yaw rate is held at 0.
// Out-of-range actions are clamped.
//
// A waypoint is reached when the drone has held within task.success_tolerance and below
// task.success_speed for task.dwell_time without a break (0: at the first step inside). The
// settled error of that waypoint is the mean distance over the hold; the crossing error is the
// distance at the hold's first step.
//
// Split as the style guide asks: EnvModel is immutable (built once from the config, shareable),
// EnvState is the mutable episode, and every random draw comes from the Rng passed in.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/sim/speed_governor.h"
#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

inline constexpr int kActionDim = 3;
inline constexpr int kMaxObsDim = 19;

// Index of each observation variable in the full (19) layout. Without accelerations the
// observation starts at kObsDx (indices shift down by 3); the optional parts follow z.
enum ObsIndex : int {
  kObsAx = 0, kObsAy, kObsAz, kObsDx, kObsDy, kObsDz, kObsVx, kObsVy, kObsVz,
  kObsRoll, kObsPitch, kObsYaw, kObsZ, kObsLastRoll, kObsLastPitch, kObsLastThrust,
  kObsFineDx, kObsFineDy, kObsFineDz
};


// Why an episode ended (kNone while running).
enum class EpisodeEnd : int { kNone = 0, kSuccess, kCrash, kOutOfRange, kTimeLimit };
const char* to_string(EpisodeEnd e);

// Episode conditions sampled from a stage at reset (or given explicitly by a scenario).
struct EpisodeConditions {
  Vec3 start = Vec3(0, 0, 1);
  Vec3 start_velocity = Vec3::Zero();  // m/s
  std::vector<Vec3> waypoints;
  double payload = 0.0;             // kg of material at start
  bool extrude = false;
  double extrude_start_time = 0.0;  // s
  Vec3 steady_wind = Vec3::Zero();  // m/s
};

// Optional overrides of what reset() samples (tests, the CLI, the evaluation protocol).
struct ResetOptions {
  bool test_mode = false;                   // fixed start regardless of the stage
  std::optional<Vec3> start;                // explicit start position
  std::vector<Vec3> waypoints;              // explicit waypoints (non-empty = use these)
  std::optional<double> payload;            // explicit payload, kg
};

struct EnvState {
  VehicleState vehicle;
  EpisodeConditions cond;
  int stage = 0;
  std::size_t waypoint_index = 0;
  Vec3 segment_start = Vec3::Zero();  // previous waypoint (or start): for cross-track deviation
  double time = 0.0;
  double time_limit = 0.0;
  double payload = 0.0;               // kg left
  double mass = 0.0;                  // current total mass (dry + payload), kg
  bool extruding = false;             // extrusion active during the last step
  Vec3 gust = Vec3::Zero();           // Gauss-Markov gust velocity, m/s
  Vec3 last_force = Vec3::Zero();     // deposition reaction force applied in the last step
  std::array<double, kActionDim> last_action{};  // clamped, normalised
  // The current hold inside the arrival criterion (dwell): steps so far, the sum of their
  // distances and the distance at the first one.
  int hold_steps = 0;
  double hold_distance_sum = 0.0;
  double hold_entry_distance = 0.0;
  bool test_mode = false;     // reset with ResetOptions::test_mode (the test protocol)
  bool succeeded = false;     // the last waypoint was reached (task.hold_after_success goes on)
  double settled_error = 0.0; // of the last waypoint, when succeeded
  double episode_return = 0.0;
  int steps = 0;
  EpisodeEnd end = EpisodeEnd::kNone;
};

struct StepResult {
  double reward = 0.0;
  bool terminated = false;  // success or failure: no bootstrapping past this step
  bool truncated = false;   // time limit: the state still has value
  bool waypoint_reached = false;
  EpisodeEnd end = EpisodeEnd::kNone;
  double distance = 0.0;    // to the target being tracked at this step, after the step
  // When waypoint_reached: the settled error (mean distance over the hold) and the crossing
  // error (distance when the hold began) of that waypoint, m.
  double settled_error = 0.0;
  double crossing_error = 0.0;
  bool done() const { return terminated || truncated; }
};

class EnvModel {
 public:
  // `cfg` must be resolved (load_experiment); it is copied.
  explicit EnvModel(const config::Experiment& cfg);

  int obs_dim() const { return obs_dim_; }
  bool observes_acceleration() const { return observe_accel_; }
  bool observes_last_action() const { return observe_last_action_; }
  int num_stages() const { return cfg_.curriculum().stage_size(); }
  const config::Stage& stage(int i) const;
  const config::Experiment& config() const { return cfg_; }
  const VehicleModel& vehicle() const { return *vehicle_; }
  double dt() const { return vehicle_->dt(); }
  double dry_mass() const { return cfg_.sim().airframe().mass(); }
  // Mass flow while extruding (kg/s) and the reaction force magnitude F = mdot v_exit (N).
  double mass_flow() const { return mass_flow_; }
  double deposition_force() const { return deposition_force_; }
  // Observation normaliser (obs_dim entries): from the config, or the built-in defaults.
  std::span<const double> norm_mean() const { return {norm_mean_.data(), static_cast<std::size_t>(obs_dim())}; }
  std::span<const double> norm_std() const { return {norm_std_.data(), static_cast<std::size_t>(obs_dim())}; }
  // Physical command for a normalised action (clamped to [-1, 1]; with env.tilt_limit DISC the
  // (roll, pitch) square is then mapped onto the unit disc along rays, one to one).
  AttitudeCommand scale_action(std::span<const float> action) const;
  // The normalised action the env applies (roll and pitch as fractions of max_tilt_command,
  // inside the disc for DISC), as scale_action computes it.
  std::array<double, kActionDim> clamp_action(std::span<const float> action) const;
  // Inverse of the roll/pitch part for a wanted (roll, pitch) / max_tilt_command (clamped).
  std::array<double, 2> tilt_to_square(double roll_fraction, double pitch_fraction) const;
  // Thrust (N) for a normalised thrust output (env.thrust_map), and its inverse (clamped).
  double thrust_of(double a) const;
  double thrust_action(double thrust) const;
  // Steps needed to hold a waypoint (task.dwell_time), at least 1.
  int dwell_steps() const { return dwell_steps_; }
  // Normalised action for a physical command (inverse of scale_action, clamped).
  std::array<float, kActionDim> unscale_action(const AttitudeCommand& cmd) const;
  // The speed governor every command passes through in step() (speed_governor.h): active when
  // env.cruise_speed and env.speed_governor_rate are both > 0.
  const SpeedGovernor& speed_governor() const { return governor_; }
  // The command step() flies for `action` in state `s`: scale_action, then the speed governor.
  AttitudeCommand command(std::span<const float> action, const EnvState& s) const;

  // Samples the episode's conditions for `stage` (respecting overrides) and resets `s`.
  void reset(int stage, const ResetOptions& opt, EnvState& s, Rng& rng) const;
  // One sample time: applies the action, steps the physics, computes reward and termination.
  StepResult step(std::span<const float> action, EnvState& s, Rng& rng) const;
  // Raw (un-normalised) observation with measurement noise drawn from rng; out has obs_dim().
  void observe(const EnvState& s, Rng& rng, std::span<float> out) const;
  // The same without noise (ground truth), for controllers and tests.
  void observe_true(const EnvState& s, std::span<float> out) const;
  // z-score normalisation in place with this model's normaliser.
  void normalize(std::span<float> obs) const;
  // The full-layout index (ObsIndex) of each observation entry, in order.
  std::vector<int> observation_layout() const;

  // Reward for moving from `p_prev` to `p` with target `target` on a segment starting at
  // `segment_start`, for stage `stage`, without the event terms (bonuses and penalties).
  double shaping_reward(int stage, const Vec3& p_prev, const Vec3& p, const Vec3& target,
                        const Vec3& segment_start) const;

 private:
  EpisodeConditions sample_conditions(const config::Stage& st, const ResetOptions& opt, Rng& rng) const;
  Vec3 sample_in_box(const config::Box& b, Rng& rng) const;
  void select(const std::array<double, kMaxObsDim>& full, std::span<float> out) const;

  // The parts of step() (env.cpp says what each does).
  struct StepLoad {
    StepInputs inputs;       // what the vehicle model integrates over the step
    double extruded = 0.0;   // payload extruded during the step, kg (taken off after it)
  };
  StepLoad step_load(const config::Stage& st, double dt, EnvState& s) const;
  double step_reward(const config::Reward& rw, const EnvState& s, const Vec3& p_prev, const Vec3& target, double d,
                     double speed, std::span<const float> action, double action_rate2) const;
  void track_arrival(const config::Reward& rw, const Vec3& target, double d, double speed, StepResult& res,
                     EnvState& s) const;
  void check_failure_or_time_limit(const config::Reward& rw, const EnvState& s, StepResult& res) const;

  config::Experiment cfg_;
  std::unique_ptr<VehicleModel> vehicle_;
  bool observe_accel_;
  bool observe_last_action_;
  int obs_dim_;
  std::vector<int> layout_;  // observation_layout()
  int dwell_steps_;
  double hover_thrust_;  // dry airframe, N
  SpeedGovernor governor_;
  double mass_flow_;
  double deposition_force_;
  std::array<double, kMaxObsDim> norm_mean_{}, norm_std_{};
};

// Cross-track distance from p to the segment [a, b] (distance to b's line if a == b: |p - b|).
double cross_track_distance(const Vec3& p, const Vec3& a, const Vec3& b);

// Convenience owner of model + state + rng for one environment (the CLI and simple tests).
class Environment {
 public:
  Environment(const config::Experiment& cfg, std::uint64_t seed);
  void reset(int stage, const ResetOptions& opt = {});
  StepResult step(std::span<const float> action);
  // Noisy raw observation of the current state.
  std::span<const float> observation() const { return {obs_.data(), static_cast<std::size_t>(model_.obs_dim())}; }
  const EnvState& state() const { return state_; }
  const EnvModel& model() const { return model_; }

 private:
  EnvModel model_;
  EnvState state_;
  Rng rng_;
  std::array<float, kMaxObsDim> obs_{};
};

}  // namespace skyforge::sim
