// Printing a part (sim/print.h): the nozzle tip against hand values, the deposition metric on
// synthetic beads with known offsets, and whole prints of a two-layer square with the PID on the
// model's own plant: the part completes, the material is conserved, the bead is near the design,
// the same seed gives the same bits, and the wind makes it worse.
#include "skyforge/sim/print.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "skyforge/common/config.h"
#include "skyforge/sim/batch_env.h"
#include "skyforge/sim/print_task.h"

namespace skyforge::sim {
namespace {

using Eigen::Vector3d;
constexpr double kDeg = std::numbers::pi / 180.0;

Toolpath square(int layers = 2, double side = 0.4) {
  std::string g = "G21\nG90\nM82\n";
  double e = 0.0;
  for (int l = 0; l < layers; ++l) {
    const double z = 0.003 * (l + 1);
    g += "G1 Z" + std::to_string(z) + " F600\nG1 X0 Y0 F6000\n";
    const double pts[4][2] = {{side, 0}, {side, side}, {0, side}, {0, 0}};
    for (const auto& p : pts) {
      e += side * 2.0;
      g += "G1 X" + std::to_string(p[0]) + " Y" + std::to_string(p[1]) + " E" + std::to_string(e) + " F12\n";
    }
  }
  ToolpathOptions o;
  o.scale = 1000.0;  // the numbers are metres, F metres per minute (F12: 0.2 m/s)
  return parse_gcode_text(g, o, "square.gcode");
}

TEST(NozzleTip, MovesWithTheAttitude) {
  const Vector3d p(1, 2, 3), down(0, 0, -0.15);
  // Level: straight below.
  EXPECT_TRUE(nozzle_tip(p, Quat::Identity(), down).isApprox(Vector3d(1, 2, 2.85), 1e-12));
  // Pitched 10 degrees (thrust towards +x): the tip swings to -x by 0.15 sin 10 = 26.0 mm.
  const Vector3d t = nozzle_tip(p, quat_from_euler(0, 10 * kDeg, 0), down);
  EXPECT_NEAR(t.x(), 1 - 0.15 * std::sin(10 * kDeg), 1e-12);
  EXPECT_NEAR(t.y(), 2, 1e-12);
  EXPECT_NEAR(t.z(), 3 - 0.15 * std::cos(10 * kDeg), 1e-12);
  // Rolled 5 degrees (thrust towards -y): the tip to +y by 0.15 sin 5 = 13.1 mm.
  EXPECT_NEAR(nozzle_tip(p, quat_from_euler(5 * kDeg, 0, 0), down).y(), 2 + 0.15 * std::sin(5 * kDeg), 1e-12);
  // An offset forward of the body turns with the yaw: 90 degrees take +x to +y.
  EXPECT_TRUE(nozzle_tip(p, quat_from_euler(0, 0, 90 * kDeg), Vector3d(0.1, 0, -0.15))
                  .isApprox(Vector3d(1, 2.1, 2.85), 1e-12));
}

// A bead laid exactly along the design, step by step (segments of `step` metres), moved by `shift`.
std::vector<BeadSegment> bead_along(const Toolpath& p, const Vector3d& shift, double step, double kg_per_m) {
  std::vector<BeadSegment> out;
  for (const auto& s : p.segments) {
    if (!s.extruding) continue;
    const int n = std::max(1, static_cast<int>(std::ceil(s.length() / step)));
    for (int j = 0; j < n; ++j) {
      BeadSegment b;
      b.a = s.start + (s.end - s.start) * (static_cast<double>(j) / n) + shift;
      b.b = s.start + (s.end - s.start) * (static_cast<double>(j + 1) / n) + shift;
      b.layer = s.layer;
      b.design_kg_per_m = kg_per_m;
      b.mass = kg_per_m * (b.b - b.a).norm();
      out.push_back(b);
    }
  }
  return out;
}

TEST(Deposition, ZeroOnTheDesignExactlyTheOffsetBesideIt) {
  const Toolpath p = square();
  const auto perfect = evaluate_deposition(p, bead_along(p, Vector3d::Zero(), 0.008, 0.0025));
  EXPECT_NEAR(perfect.mean_error, 0.0, 1e-12);
  EXPECT_NEAR(perfect.max_error, 0.0, 1e-12);
  EXPECT_NEAR(perfect.coverage, 1.0, 1e-12);
  EXPECT_NEAR(perfect.linear_density_error, 0.0, 1e-12);
  EXPECT_NEAR(perfect.design_length, 3.2, 1e-9);
  EXPECT_NEAR(perfect.bead_length, 3.2, 1e-9);
  EXPECT_GE(perfect.samples, 3200);  // every millimetre
  ASSERT_EQ(perfect.layers.size(), 2u);
  // Above the design by d: every sample exactly d away (mean, p95, max), covered while d is
  // within the coverage radius.
  for (double d : {0.002, 0.005, 0.009}) {
    const auto up = evaluate_deposition(p, bead_along(p, Vector3d(0, 0, d), 0.008, 0.0025));
    EXPECT_NEAR(up.mean_error, d, 1e-12) << d;
    EXPECT_NEAR(up.p95_error, d, 1e-12) << d;
    EXPECT_NEAR(up.max_error, d, 1e-12) << d;
    EXPECT_NEAR(up.coverage, 1.0, 1e-12) << d;
  }
  const auto far = evaluate_deposition(p, bead_along(p, Vector3d(0, 0, 0.02), 0.008, 0.0025));
  EXPECT_NEAR(far.mean_error, 0.02, 1e-12);
  EXPECT_NEAR(far.coverage, 0.0, 1e-12);
  // Sideways by 5 mm: the two sides across the shift are 5 mm off, the two along it stay on their
  // lines (their ends run 5 mm past the corner, still within 5 mm): the mean is half the shift.
  const auto side = evaluate_deposition(p, bead_along(p, Vector3d(0, -0.005, 0), 0.008, 0.0025));
  EXPECT_NEAR(side.max_error, 0.005, 1e-12);
  EXPECT_NEAR(side.mean_error, 0.0025, 1e-4);
  // Half the bead missing: half the design covered.
  auto half = bead_along(p, Vector3d::Zero(), 0.008, 0.0025);
  half.resize(half.size() / 2);
  EXPECT_NEAR(evaluate_deposition(p, half).coverage, 0.5, 0.01);
  // Twice the material on every millimetre: 100 % over-extrusion; the bias says which way.
  auto thick = bead_along(p, Vector3d::Zero(), 0.008, 0.0025);
  for (auto& b : thick) b.mass *= 2;
  const auto t = evaluate_deposition(p, thick);
  EXPECT_NEAR(t.linear_density_error, 1.0, 1e-12);
  EXPECT_NEAR(t.linear_density_bias, 1.0, 1e-12);
  auto thin = bead_along(p, Vector3d::Zero(), 0.008, 0.0025);
  for (auto& b : thin) b.mass *= 0.75;
  EXPECT_NEAR(evaluate_deposition(p, thin).linear_density_bias, -0.25, 1e-12);
}

// The Skyforge arm's plant at its model (no family), the print stage of deploy/configs/print.pbtxt.
config::Experiment print_config(bool wind) {
  std::vector<std::string> sets = {
      "curriculum { enabled: false stage { name: \"P\" print_task: true random_start: false min_waypoints: 1 "
      "max_waypoints: 1 "
      "noise_accel: 0.2 noise_position: 0.01 noise_velocity: 0.02 noise_attitude: 0.005 " +
          std::string(wind ? "wind { steady_speed { lo: 3 hi: 3 } gust_std: 1 gust_time_constant: 1 gust_vertical_fraction: 0.3 } " : "") +
          "} }",
      "print { stage: \"P\" material: 0.02 }", "env { observe_reference: true }"};
  config::Experiment cfg = load_experiment("", sets);
  *cfg.mutable_sim()->mutable_plant() = nominal_plant(cfg);
  return cfg;
}

PrintResult print_with_pid(const config::Experiment& cfg, const Toolpath& path, std::uint64_t seed) {
  const EnvModel model(cfg);
  const PrintJob job(model, path);
  PidController pid(cfg.pid_payload(), model);
  pid.reset();
  return job.fly([&](std::span<const float> obs) { return pid.act(obs); }, seed);
}

TEST(PrintJob, PidPrintsTheSquareAndConservesMaterial) {
  const Toolpath path = square();
  const config::Experiment cfg = print_config(false);
  const PrintResult r = print_with_pid(cfg, path, 11);
  ASSERT_EQ(r.end, PrintEnd::kDone);
  EXPECT_EQ(r.layers, 2);
  EXPECT_EQ(r.layers_completed, 2);
  // The reservoir held the part's material: all of it fed, laid or lost, none left.
  EXPECT_NEAR(r.fed_kg, 0.02, 1e-9);
  EXPECT_NEAR(r.laid_kg + r.lost_kg, r.fed_kg, 1e-12);
  EXPECT_NEAR(r.payload_left_kg, 0.0, 1e-9);
  EXPECT_NEAR(r.deposition.laid_kg, r.laid_kg, 1e-12);
  // The PID's bead on its own plant in calm air with noise: measured 8-12 mm mean here; a broken
  // offset, feed-forward or frame lands several centimetres off.
  EXPECT_LT(r.deposition.mean_error, 0.02);
  EXPECT_GT(r.deposition.coverage, 0.5);
  EXPECT_GT(r.deposition.samples, 2500);
  // The print took the reference's time; the design is on the plate.
  const EnvModel model(cfg);
  const PrintJob job(model, path);
  EXPECT_NEAR(r.print_time_s, std::ceil(job.reference().duration() / model.dt() - 1e-9) * model.dt(), 1e-9);
  EXPECT_NEAR(job.path().layers[0].z, cfg.print().plate_height() + 0.003, 1e-12);

  // Deterministic: the same seed, the same bits.
  const PrintResult again = print_with_pid(cfg, path, 11);
  ASSERT_EQ(again.steps.size(), r.steps.size());
  EXPECT_EQ(again.deposition.mean_error, r.deposition.mean_error);
  EXPECT_EQ(again.steps.back().tip, r.steps.back().tip);
  // Another seed, other noise: another bead.
  EXPECT_NE(print_with_pid(cfg, path, 12).deposition.mean_error, r.deposition.mean_error);
}

TEST(PrintJob, WindPushesTheBeadOff) {
  const Toolpath path = square();
  const PrintResult calm = print_with_pid(print_config(false), path, 5);
  const PrintResult windy = print_with_pid(print_config(true), path, 5);
  ASSERT_EQ(calm.end, PrintEnd::kDone);
  EXPECT_GT(windy.deposition.mean_error, calm.deposition.mean_error);
}

TEST(PrintJob, RefusesAPathWithoutExtrusion) {
  ToolpathOptions o;
  o.scale = 1000.0;
  const Toolpath travel = parse_gcode_text("G1 X1 Y0 F600\n", o, "t.gcode");
  const config::Experiment cfg = print_config(false);
  const EnvModel model(cfg);
  EXPECT_THROW(PrintJob(model, travel), ReferenceError);
  // A config whose observation has no reference cannot fly a print.
  config::Experiment blind = cfg;
  blind.mutable_env()->set_observe_reference(false);
  const EnvModel blind_model(blind);
  EXPECT_THROW(PrintJob(blind_model, square()), ReferenceError);
}

// The training episodes of a printing stage: valid toolpaths of the configured layers, each
// starting as a print does, at one speed in the range; different seeds, different shapes.
TEST(PrintTask, TrainingEpisodesAreRandomPartsOnThePlate) {
  const config::Experiment cfg = print_config(false);
  const config::Print& pr = cfg.print();
  double min_duration = 1e9, max_duration = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    Rng rng(seed);
    const auto ep = training_episode(pr, rng);
    ASSERT_EQ(ep->path.layers.size(), pr.train_layers()) << seed;
    EXPECT_NEAR(ep->path.layers[0].z, pr.plate_height() + 0.003, 1e-9);
    EXPECT_NEAR(ep->kg_per_e, pr.train_kg_per_m(), 1e-15);
    const Reference& r = ep->reference;
    EXPECT_GT(r.extrude_length(), 0.2) << seed;
    const ReferenceSample s0 = r.at(0.0);
    EXPECT_NEAR(s0.position.z(), pr.plate_height() + 0.003 + pr.approach_height(), 1e-9);
    EXPECT_FALSE(s0.extruding);
    EXPECT_LE(ep->path.extrude_bounds.size().head<2>().maxCoeff(), 1.2 * pr.train_size()) << seed;  // about that size
    double top = 0.0;
    for (double t = 0; t < r.duration(); t += 0.01)
      if (r.at(t).extruding) top = std::max(top, r.at(t).speed);
    EXPECT_LE(top, pr.train_speed().hi() + 1e-9);
    min_duration = std::min(min_duration, r.duration());
    max_duration = std::max(max_duration, r.duration());
  }
  EXPECT_LT(min_duration, max_duration);  // shapes and speeds vary
}

// The environment's printing task: the observation's target is the tip's reference point and
// its reference slots carry the reference's velocity and look-ahead (in the heading frame); the
// extruder drains the payload along the reference; the PID (flying from the observation alone)
// ends the episode a success; a policy that does nothing crashes the tip into the plate.
TEST(PrintTask, EnvironmentObservesTheReferenceAndEndsOnIt) {
  config::Experiment cfg = print_config(false);
  cfg.mutable_curriculum()->mutable_stage(0)->mutable_payload()->set_lo(0.03);
  cfg.mutable_curriculum()->mutable_stage(0)->mutable_payload()->set_hi(0.03);
  cfg.mutable_curriculum()->mutable_stage(0)->set_noise_position(0);
  cfg.mutable_curriculum()->mutable_stage(0)->set_noise_velocity(0);
  cfg.mutable_curriculum()->mutable_stage(0)->set_noise_attitude(0);
  cfg.mutable_curriculum()->mutable_stage(0)->set_noise_accel(0);
  cfg.mutable_sim()->mutable_plant()->mutable_initial_yaw()->set_lo(0.7);  // a turned heading
  cfg.mutable_sim()->mutable_plant()->mutable_initial_yaw()->set_hi(0.7);
  const EnvModel model(cfg);
  Rng rng(3);
  EnvState s;
  model.reset(0, {}, s, rng);
  ASSERT_TRUE(s.print);
  std::vector<float> obs(static_cast<std::size_t>(model.obs_dim()));
  PidController pid(cfg.pid_payload(), model);
  const double L = cfg.env().reference_lookahead();
  StepResult res;
  double payload0 = s.payload;
  int steps = 0;
  do {
    model.observe(s, rng, obs);
    const Reference& r = s.print->reference;
    const ReferenceSample now = r.at(s.time);
    const double c = std::cos(-s.flight.yaw_setpoint), sn = std::sin(-s.flight.yaw_setpoint);
    auto turned = [&](const Vec3& w) { return Vec3(c * w.x() - sn * w.y(), sn * w.x() + c * w.y(), w.z()); };
    // The level body's target (the tip on the reference) from the measurement (observation latency).
    const Vec3 d = turned(now.position - s.print->offset - s.measured.position);
    const Vec3 v = turned(now.velocity), a1 = turned(r.at(s.time + L).position - now.position);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(obs[static_cast<std::size_t>(model.obs_index(kObsDx + k))], d[k], 1e-5);
      EXPECT_NEAR(obs[static_cast<std::size_t>(model.obs_index(kObsRefVx + k))], v[k], 1e-5);
      EXPECT_NEAR(obs[static_cast<std::size_t>(model.obs_index(kObsAhead1X + k))], a1[k], 1e-5);
    }
    res = model.step(pid.act(obs), s, rng);
    ++steps;
  } while (!res.done());
  EXPECT_EQ(res.end, EpisodeEnd::kSuccess) << "after " << s.time << " s, tip error " << res.distance;
  EXPECT_NEAR(s.time, s.print->reference.duration(), model.dt());
  EXPECT_GT(res.settled_error, 0.0);
  EXPECT_LT(res.settled_error, 0.02);  // the tip's mean error to the reference (PID: about 5 mm)
  EXPECT_GE(res.crossing_error, res.settled_error);
  // The reservoir drained by the reference's bead at 2.5 g/m (or ran dry).
  EXPECT_NEAR(payload0 - s.payload, std::min(payload0, cfg.print().train_kg_per_m() * s.print->reference.extrude_length()), 1e-9);
  EXPECT_TRUE(res.truncated);  // the reference's end: the state still has value

  // Doing nothing: the untrained policy's zero action holds against the estimate, and the
  // reference leaves it behind: out of range (or into the plate), with the crash penalty.
  EnvState idle;
  model.reset(0, {}, idle, rng);
  StepResult r2;
  std::array<float, kActionDim> zero{};
  do {
    model.observe(idle, rng, obs);
    r2 = model.step(zero, idle, rng);
  } while (!r2.done());
  EXPECT_NE(r2.end, EpisodeEnd::kSuccess);
}

// Residual control (env.residual_base): the action corrects the memoryless base PID. A zero
// correction flies the PID's own print, bit for bit; a correction moves the flown command by
// residual_scale times itself, clamped; the PID's gains must need no memory.
TEST(Residual, ZeroCorrectionFliesThePidAndACorrectionAddsItsScale) {
  config::Experiment plain = print_config(false);
  config::Experiment res = plain;
  res.mutable_env()->set_residual_base(config::Env::BASE_PID_PAYLOAD);
  res.mutable_env()->set_residual_scale(0.3);
  ASSERT_TRUE(validate_experiment(res).empty());
  const EnvModel pm(plain), rm(res);
  Rng ra(21), rb(21);
  EnvState a, b;
  pm.reset(0, {}, a, ra);
  rm.reset(0, {}, b, rb);
  std::vector<float> oa(static_cast<std::size_t>(pm.obs_dim())), ob(oa.size());
  PidController pid(plain.pid_payload(), pm);
  pid.reset();
  const std::array<float, kActionDim> zero{};
  StepResult sa, sb;
  int steps = 0;
  do {
    pm.observe(a, ra, oa);
    rm.observe(b, rb, ob);
    const auto u = pid.act(oa);
    const auto flown = rm.flown_action(zero, b);
    for (int k = 0; k < kActionDim; ++k) ASSERT_EQ(flown[k], u[k]) << "step " << steps;
    sa = pm.step(u, a, ra);
    sb = rm.step(zero, b, rb);
    ++steps;
  } while (!sa.done() && !sb.done());
  EXPECT_EQ(sa.end, sb.end);
  EXPECT_EQ(a.vehicle.position, b.vehicle.position);
  EXPECT_EQ(a.episode_return, b.episode_return);
  EXPECT_GT(steps, 100);

  // A correction: base + 0.3 a, each component clamped to [-1, 1].
  EnvState c;
  Rng rc(4);
  rm.reset(0, {}, c, rc);
  rm.observe(c, rc, ob);
  const auto base = rm.flown_action(zero, c);
  const std::array<float, kActionDim> push{0.5f, -1.0f, 1.0f};
  const auto moved = rm.flown_action(push, c);
  for (int k = 0; k < kActionDim; ++k)
    EXPECT_FLOAT_EQ(moved[k], std::clamp(base[k] + 0.3f * push[k], -1.0f, 1.0f)) << k;
  // Without a base the action is flown as it is.
  EnvState d;
  Rng rd(4);
  pm.reset(0, {}, d, rd);
  pm.observe(d, rd, oa);
  const auto same = pm.flown_action(push, d);
  for (int k = 0; k < kActionDim; ++k) EXPECT_EQ(same[k], push[k]);

  // Gains with memory are refused, by name; without_residual takes the base away.
  config::Experiment memory = res;
  memory.mutable_pid_payload()->set_vel_ki(1.0);
  const auto errors = validate_experiment(memory);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("env.residual_base"), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("vel_ki"), std::string::npos) << errors[0];
  EXPECT_EQ(without_residual(res).env().residual_base(), config::Env::NO_BASE);
}

// A checkpoint of a batch mid-print: the parts are not stored, so a restored batch starts each
// printing episode over with a new part (at its start, observed), and steps on.
TEST(PrintTask, ARestoredBatchStartsItsPrintsOver) {
  const config::Experiment cfg = print_config(false);
  BatchEnv a(cfg, 2, 5);
  BatchStep out;
  std::vector<float> zero(2 * kActionDim, 0.0f);
  for (int k = 0; k < 30; ++k) a.step(zero, out);
  ASSERT_GT(a.state(0).time, 0.5);
  const auto saved = a.save_state();
  BatchEnv b(cfg, 2, 99);
  b.restore_state(saved);
  std::vector<float> obs(static_cast<std::size_t>(b.obs_dim()));
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_TRUE(b.state(i).print) << i;
    EXPECT_EQ(b.state(i).time, 0.0);
    EXPECT_EQ(b.state(i).track_steps, 0);
    b.model().observe_true(b.state(i), obs);
    const auto got = b.observations().subspan(i * obs.size(), obs.size());
    const int dz = b.model().obs_index(kObsDz);
    EXPECT_NEAR(got[static_cast<std::size_t>(dz)], obs[static_cast<std::size_t>(dz)], 0.05);  // observed, with noise
  }
  b.step(zero, out);
  EXPECT_GT(b.state(0).time, 0.0);
}

}  // namespace
}  // namespace skyforge::sim
