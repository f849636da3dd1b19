// The paper's MDP over a vehicle model: waypoint navigation with curriculum stages, material
// deposition (mass change and reaction force), wind, uniform measurement noise, and a flown
// vehicle that may differ from the model per episode (sim.plant: domain randomisation,
// latencies).
//
// Observation and command: skyforge/flight/flight_command.h, the one code the simulator and the
// exported controllers share. observe() measures the state (noise, observation latency) and
// builds the raw observation from it; step() turns the action into the flight command for that
// observation (clamp, tilt disc, thrust map, speed governor, rate limit), keeps it in the
// observed command history, delays it by the plant's command latency and flies it. Noise is
// uniform in [-w, w] per measured quantity (acceleration, position, velocity, attitude; d and z
// share the position noise), measurement only: it never enters the dynamics.
//
// A waypoint is reached when the drone has held within task.success_tolerance and below
// task.success_speed for task.dwell_time without a break (0: at the first step inside). The
// settled error of that waypoint is the mean distance over the hold; the crossing error is the
// distance at the hold's first step. With task.settle_time the episode goes on that long after
// the last waypoint, and its settled error is the mean distance over that time instead.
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
#include "skyforge/flight/flight_command.h"
#include "skyforge/sim/print_task.h"
#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

inline constexpr int kActionDim = 3;
inline constexpr int kMaxObsDim = SKYFORGE_FC_NUM_SLOTS;
inline constexpr int kMaxCommandDelay = 4;  // = kMaxCommandLatency (common/config.h)

// Each observation slot (flight_command.h); EnvModel::observation_layout() lists the present
// ones in order, EnvModel::obs_index() finds one.
enum ObsIndex : int {
  kObsAx = SKYFORGE_FC_AX, kObsAy, kObsAz, kObsDx, kObsDy, kObsDz, kObsVx, kObsVy, kObsVz,
  kObsRoll, kObsPitch, kObsYaw, kObsZ, kObsLastRoll, kObsLastPitch, kObsLastThrust,
  kObsFineDx, kObsFineDy, kObsFineDz, kObsLast2Roll, kObsLast2Pitch, kObsLast2Thrust,
  kObsLast3Roll, kObsLast3Pitch, kObsLast3Thrust, kObsDistX, kObsDistY, kObsDistZ,
  kObsRefVx, kObsRefVy, kObsRefVz, kObsAhead1X, kObsAhead1Y, kObsAhead1Z, kObsAhead2X, kObsAhead2Y, kObsAhead2Z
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
  // The printing task with this part (else a stage with print_task draws a training episode).
  std::shared_ptr<const PrintEpisode> print;
};

struct EnvState {
  VehicleState vehicle;
  EpisodeConditions cond;
  PlantInstance plant;                // how this episode's vehicle differs from the model
  int stage = 0;
  std::size_t waypoint_index = 0;
  Vec3 segment_start = Vec3::Zero();  // previous waypoint (or start): for cross-track deviation
  double time = 0.0;
  double time_limit = 0.0;
  double payload = 0.0;               // kg left
  double mass = 0.0;                  // the model's total mass (dry + payload), kg: what controllers know
  bool extruding = false;             // extrusion active during the last step
  Vec3 gust = Vec3::Zero();           // Gauss-Markov gust velocity, m/s
  Vec3 last_force = Vec3::Zero();     // deposition reaction force applied in the last step
  std::array<double, kActionDim> last_action{};  // the policy's last action, clamped, normalised
  skyforge_fc_state flight{};         // the controller's memory: heading held, flown commands
  std::array<float, kMaxObsDim> obs{};  // the last raw observation (what the next command uses)
  // Flown commands not yet acted on (command latency): [0] the newest.
  std::array<AttitudeCommand, kMaxCommandDelay + 1> pending{};
  VehicleState measured;              // the state observation_latency old (the last step's probe)
  // The current hold inside the arrival criterion (dwell): steps so far, the sum of their
  // distances and the distance at the first one.
  int hold_steps = 0;
  double hold_distance_sum = 0.0;
  double hold_entry_distance = 0.0;
  bool test_mode = false;     // reset with ResetOptions::test_mode (the test protocol)
  bool succeeded = false;     // the last waypoint was reached (task.hold_after_success goes on)
  double settled_error = 0.0; // of the last waypoint, when succeeded
  double crossing_error = 0.0;  // of the last waypoint, when succeeded
  // The settle window after the last waypoint (task.settle_time): steps so far, distance sum.
  int settle_steps = 0;
  double settle_sum = 0.0;
  double episode_return = 0.0;
  int steps = 0;
  EpisodeEnd end = EpisodeEnd::kNone;
  // The printing task (null otherwise): the part and its reference; the tip's error to the
  // reference summed over the extruding steps, their count and the largest.
  std::shared_ptr<const PrintEpisode> print;
  double track_sum = 0.0, track_max = 0.0;
  int track_steps = 0;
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
  bool observes_acceleration() const { return flight_.observe_acceleration != 0; }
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
  // The flight command's constants (flight/flight_params.h) this model flies with.
  const skyforge_fc_params& flight() const { return flight_; }
  // Physical command for a normalised action before the governor and the rate limit (clamp,
  // tilt disc, scaling; the thrust map at `mass`, the model's dry mass by default).
  AttitudeCommand scale_action(std::span<const float> action, double mass = 0.0) const;
  // The normalised action the env applies (roll and pitch as fractions of max_tilt_command,
  // inside the disc for DISC), as scale_action computes it.
  std::array<double, kActionDim> clamp_action(std::span<const float> action) const;
  // Inverse of the roll/pitch part for a wanted (roll, pitch) / max_tilt_command (clamped).
  std::array<double, 2> tilt_to_square(double roll_fraction, double pitch_fraction) const;
  // Thrust (N) for a normalised thrust output (env.thrust_map) at `mass` (0: the dry mass),
  // and its inverse (clamped).
  double thrust_of(double a, double mass = 0.0) const;
  double thrust_action(double thrust, double mass = 0.0) const;
  // What the observation's target is now: the waypoint tracked, or the printing task's
  // reference point at the state's time.
  Vec3 target(const EnvState& s) const;
  // Steps needed to hold a waypoint (task.dwell_time), at least 1.
  int dwell_steps() const { return dwell_steps_; }
  // Steps the episode goes on after the last waypoint to measure the settled error.
  int settle_steps() const { return settle_steps_; }
  // Normalised action for a physical command (inverse of scale_action, clamped).
  std::array<float, kActionDim> unscale_action(const AttitudeCommand& cmd, double mass = 0.0) const;
  // The command step() flies for `action` in state `s` (from its last observation): the full
  // flight command of flight_command.h, at the heading s holds.
  AttitudeCommand command(std::span<const float> action, const EnvState& s) const;

  // Samples the episode's conditions and plant for `stage` (respecting overrides) and resets `s`.
  void reset(int stage, const ResetOptions& opt, EnvState& s, Rng& rng) const;
  // One sample time: applies the action, steps the physics, computes reward and termination.
  // Under env.residual_base the action is a correction: flown_action() is what is flown.
  StepResult step(std::span<const float> action, EnvState& s, Rng& rng) const;
  // What step() flies for `action` in state `s`: the action itself, or under env.residual_base
  // clamp(base(s.obs) + residual_scale * action, -1, 1) with the memoryless base PID.
  std::array<float, kActionDim> flown_action(std::span<const float> action, const EnvState& s) const;
  // The flight part of step() alone: the command, its latency, the gusts, the deposition and the
  // physics; no reward, no arrival, no termination (the printing task, sim/print.h, judges its
  // own). With extrude_kg, that much payload leaves during the step (with its reaction force)
  // instead of the stage's extrusion. Returns the action's squared change, |a - a_prev|^2.
  double fly(std::span<const float> action, EnvState& s, Rng& rng, std::optional<double> extrude_kg = {}) const;
  // Raw (un-normalised) observation with measurement noise drawn from rng; out has obs_dim().
  // Keeps it in s.obs (the next command is computed from it); the first one after a reset takes
  // the heading.
  void observe(EnvState& s, Rng& rng, std::span<float> out) const;
  // The same without noise and latency (ground truth), for controllers and tests; s is unchanged.
  void observe_true(const EnvState& s, std::span<float> out) const;
  // z-score normalisation in place with this model's normaliser.
  void normalize(std::span<float> obs) const;
  // The slot (ObsIndex) of each observation entry, in order.
  std::vector<int> observation_layout() const;
  // The index of slot `slot` in the observation, or -1 when it is not observed.
  int obs_index(int slot) const { return index_[static_cast<std::size_t>(slot)]; }

  // Reward for moving from `p_prev` to `p` with target `target` on a segment starting at
  // `segment_start`, for stage `stage`, without the event terms (bonuses and penalties).
  double shaping_reward(int stage, const Vec3& p_prev, const Vec3& p, const Vec3& target,
                        const Vec3& segment_start) const;

 private:
  EpisodeConditions sample_conditions(const config::Stage& st, const ResetOptions& opt, Rng& rng) const;
  PlantInstance sample_plant(Rng& rng) const;
  Vec3 sample_in_box(const config::Box& b, Rng& rng) const;

  // The parts of step() (env.cpp says what each does).
  struct StepLoad {
    StepInputs inputs;       // what the vehicle model integrates over the step
    double extruded = 0.0;   // payload extruded during the step, kg (taken off after it)
  };
  StepLoad step_load(const config::Stage& st, double dt, EnvState& s) const;
  StepLoad given_load(double kg, double dt, EnvState& s) const;
  StepInputs flight_inputs(const EnvState& s) const;
  double step_reward(const config::Reward& rw, const EnvState& s, const Vec3& p_prev, const Vec3& target, double d,
                     double speed, std::span<const float> action, double action_rate2) const;
  void track_arrival(const config::Reward& rw, const Vec3& target, double d, double speed, StepResult& res,
                     EnvState& s) const;
  void check_failure_or_time_limit(const config::Reward& rw, const EnvState& s, StepResult& res) const;
  StepResult print_step(std::span<const float> action, EnvState& s, Rng& rng) const;
  // The reference slots of the observation (observe_reference) for state s.
  void observe_reference(const EnvState& s, const skyforge_fc_state& flight, std::span<float> out) const;
  // Builds the raw observation of a measured state (flight_command.h) into out.
  void observation_of(const Vec3& acc, const Vec3& pos, const Vec3& vel, const Vec3& euler, const Vec3& target,
                      double mass, skyforge_fc_state& flight, std::span<float> out) const;

  config::Experiment cfg_;
  std::unique_ptr<VehicleModel> vehicle_;
  skyforge_fc_params flight_;
  std::array<int, kMaxObsDim> index_{};
  int obs_dim_;
  std::vector<int> layout_;  // observation_layout()
  int dwell_steps_;
  int settle_steps_;  // task.settle_time in steps (0: none)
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
