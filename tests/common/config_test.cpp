#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <numbers>

#include "skyforge/common/config.h"

namespace skyforge {
namespace {

std::string error_of(const std::string& text, std::vector<std::string> sets = {}) {
  try {
    resolve_experiment(text, "test.pbtxt", sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, PaperArmHasThePaperValues) {
  const config::Experiment e = resolve_experiment("arm: PAPER", "t");
  EXPECT_EQ(e.arm(), config::Experiment::PAPER);
  EXPECT_DOUBLE_EQ(e.sim().dt(), 0.01);
  EXPECT_DOUBLE_EQ(e.sim().airframe().mass(), 0.1);
  EXPECT_DOUBLE_EQ(e.sim().airframe().guidance().roll_kp(), 3402.97);
  EXPECT_DOUBLE_EQ(e.sim().airframe().guidance().roll_kd(), 116.67);
  EXPECT_DOUBLE_EQ(e.sim().airframe().guidance().thrust_kp(), 3900);
  EXPECT_DOUBLE_EQ(e.sim().airframe().guidance().yaw_rate_kp(), 1950);
  EXPECT_DOUBLE_EQ(e.env().max_thrust_command(), 10);
  EXPECT_NEAR(e.env().max_tilt_command(), std::numbers::pi / 2, 1e-15);
  EXPECT_DOUBLE_EQ(e.env().deposition().density(), 1700);
  EXPECT_DOUBLE_EQ(e.env().deposition().nozzle_diameter(), 0.008);
  EXPECT_DOUBLE_EQ(e.env().deposition().exit_speed(), 0.5);
  EXPECT_DOUBLE_EQ(e.env().task().success_speed(), 0.1);
  EXPECT_DOUBLE_EQ(e.env().task().crash_height(), 0.1);
  EXPECT_DOUBLE_EQ(e.env().task().max_distance(), 10);
  ASSERT_EQ(e.curriculum().stage_size(), 4);
  EXPECT_EQ(e.curriculum().stage(0).name(), "C1_basic_navigation");
  EXPECT_EQ(e.curriculum().stage(3).name(), "C4_disturbances");
  // The paper's envelope and criterion: per-axis tilt, linear thrust map, 13 observations,
  // arrival at the first step inside 0.1 m, success is terminal, promotion on training episodes.
  EXPECT_EQ(e.sim().airframe().preset(), "paper_100g");
  EXPECT_EQ(e.env().tilt_limit(), config::Env::PER_AXIS);
  EXPECT_EQ(e.env().thrust_map(), config::Env::LINEAR);
  EXPECT_FALSE(e.env().observe_last_action());
  EXPECT_EQ(observation_dim(e.env()), 13);
  EXPECT_DOUBLE_EQ(e.env().task().success_tolerance(), 0.1);
  EXPECT_DOUBLE_EQ(e.env().task().dwell_time(), 0.0);
  EXPECT_TRUE(e.env().task().success_terminates());
  EXPECT_EQ(e.curriculum().gate(), config::Curriculum::TRAINING_EPISODES);
  EXPECT_DOUBLE_EQ(e.curriculum().earlier_stage_fraction(), 0.0);
  EXPECT_EQ(e.schedule().mode(), config::Schedule::PER_EPISODE);
  EXPECT_EQ(e.agent().actor_hidden_size(), 2);
  EXPECT_EQ(e.agent().actor_hidden(0), 400);
  EXPECT_FALSE(e.agent().mirror_augmentation());
  EXPECT_TRUE(validate_experiment(e).empty());
}

TEST(Config, DefaultArmIsSkyforge) {
  // docs/SIMULATOR.md "Two arms": no arm named means SKYFORGE, laid over the paper's defaults.
  const config::Experiment e = default_experiment();
  EXPECT_EQ(e.arm(), config::Experiment::SKYFORGE);
  EXPECT_EQ(resolve_experiment("", "t").SerializeAsString(), e.SerializeAsString());
  EXPECT_EQ(resolve_experiment("arm: SKYFORGE", "t").SerializeAsString(), e.SerializeAsString());
  // The envelope: tilt disc of 35 deg, the printer airframe's 3.5 N, cruise speed 2 m/s.
  EXPECT_EQ(e.sim().airframe().preset(), "printer_100g");
  EXPECT_DOUBLE_EQ(e.sim().airframe().mass(), 0.1);
  EXPECT_DOUBLE_EQ(e.sim().airframe().max_thrust(), 3.5);
  EXPECT_DOUBLE_EQ(e.sim().airframe().drag_linear(), 0.02);
  EXPECT_DOUBLE_EQ(e.sim().airframe().drag_quadratic(), 0.006);
  EXPECT_NEAR(e.env().max_tilt_command(), 35.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_EQ(e.env().tilt_limit(), config::Env::DISC);
  EXPECT_DOUBLE_EQ(e.env().max_thrust_command(), 3.5);
  EXPECT_DOUBLE_EQ(e.env().cruise_speed(), 2.0);
  // The heading frame (no yaw): a, d, v, tilt, z (12), the last two flown commands (6), the
  // fine-scale error (3) and the disturbance estimate (3, only with the accelerations).
  EXPECT_EQ(e.env().frame(), config::Env::HEADING);
  EXPECT_EQ(e.env().command_history(), 2u);
  EXPECT_EQ(observation_dim(e.env()), 12 + 6 + 3 + 3);
  config::Env no_accel = e.env();
  no_accel.set_observe_acceleration(false);
  EXPECT_EQ(observation_dim(no_accel), 9 + 6 + 3);
  // Settled arrival: 0.5 s inside 5 cm below 0.1 m/s; the final success is not terminal.
  EXPECT_DOUBLE_EQ(e.env().task().success_tolerance(), 0.05);
  EXPECT_DOUBLE_EQ(e.env().task().success_speed(), 0.1);
  EXPECT_DOUBLE_EQ(e.env().task().dwell_time(), 0.5);
  EXPECT_FALSE(e.env().task().success_terminates());
  // The paper's values the arm does not touch survive under it.
  EXPECT_DOUBLE_EQ(e.sim().gravity(), 9.81);
  EXPECT_DOUBLE_EQ(e.env().deposition().density(), 1700);
  EXPECT_DOUBLE_EQ(e.env().task().crash_height(), 0.1);
  // Thrust/weight 2-2.5 with the heaviest payload of the curriculum (SPEC "Two arms").
  double heaviest = 0;
  for (const auto& st : e.curriculum().stage()) heaviest = std::max(heaviest, st.payload().hi());
  const double tw = e.env().max_thrust_command() / ((0.1 + heaviest) * e.sim().gravity());
  EXPECT_GE(tw, 2.0);
  EXPECT_LE(tw, 2.5);
  // Curriculum: evaluation-gated promotion, a share of earlier stages, the paper's four stages
  // with deposition along the path from C3 on; a per-step update schedule.
  EXPECT_EQ(e.curriculum().gate(), config::Curriculum::EVALUATION);
  EXPECT_GT(e.curriculum().earlier_stage_fraction(), 0.0);
  ASSERT_EQ(e.curriculum().stage_size(), 4);
  EXPECT_EQ(e.curriculum().stage(0).name(), "C1_basic_navigation");
  EXPECT_TRUE(e.curriculum().stage(2).extrude_from_first_waypoint());
  EXPECT_EQ(e.schedule().mode(), config::Schedule::PER_STEP);
  EXPECT_TRUE(validate_experiment(e).empty());
  // Both PID baselines are configured; the payload-tuned one estimates the mass.
  EXPECT_EQ(e.pid().label(), "PID nominal");
  EXPECT_EQ(e.pid_payload().label(), "PID payload-tuned");
  EXPECT_GT(e.pid_payload().mass_estimate_time_constant(), 0.0);
  EXPECT_DOUBLE_EQ(e.pid().mass_estimate_time_constant(), 0.0);
}

TEST(Config, ArmIsChosenByTheLastLayerThatNamesIt) {
  // A --set snippet's arm wins over the file's; the file's fields lie over the arm's defaults.
  const auto p = resolve_experiment("arm: SKYFORGE", "t", {"arm: PAPER"});
  EXPECT_EQ(p.arm(), config::Experiment::PAPER);
  EXPECT_DOUBLE_EQ(p.env().max_thrust_command(), 10);
  const auto s = resolve_experiment("arm: PAPER", "t", {"seed: 3", "arm: SKYFORGE"});
  EXPECT_EQ(s.arm(), config::Experiment::SKYFORGE);
  EXPECT_DOUBLE_EQ(s.env().max_thrust_command(), 3.5);
  EXPECT_EQ(s.seed(), 3u);
  const auto over = resolve_experiment("env { max_thrust_command: 3 task { dwell_time: 0.2 } }", "t");
  EXPECT_DOUBLE_EQ(over.env().max_thrust_command(), 3);
  EXPECT_DOUBLE_EQ(over.env().task().dwell_time(), 0.2);
  EXPECT_DOUBLE_EQ(over.env().task().success_tolerance(), 0.05);  // the arm's, untouched
  // arm_defaults: the two overlays without preset or validation.
  EXPECT_EQ(arm_defaults(config::Experiment::PAPER).arm(), config::Experiment::PAPER);
  EXPECT_EQ(arm_defaults(config::Experiment::SKYFORGE).env().tilt_limit(), config::Env::DISC);
}

TEST(Config, UserFieldsOverrideAndListsReplace) {
  const auto e = resolve_experiment(
      "seed: 42 sim { substeps: 4 } curriculum { stage { name: \"only\" } }", "t");
  EXPECT_EQ(e.seed(), 42u);
  EXPECT_EQ(e.sim().substeps(), 4u);
  EXPECT_DOUBLE_EQ(e.sim().dt(), default_experiment().sim().dt());  // untouched default survives
  ASSERT_EQ(e.curriculum().stage_size(), 1);  // replaced, not appended
  EXPECT_EQ(e.curriculum().stage(0).name(), "only");
}

TEST(Config, OverlayReplacesListsMergesMessagesAndSetsScalars) {
  config::Experiment base, overlay;
  parse_text_config(
      "seed: 1 name: \"base\" agent { actor_hidden: [400, 300] critic_hidden: [64] gamma: 0.9 } "
      "env { normalizer { mean: [1, 2] std: [3] } } "
      "curriculum { stage { name: \"a\" } stage { name: \"b\" } }",
      "base", base);
  parse_text_config(
      "seed: 2 agent { actor_hidden: [32] } env { normalizer { std: [5, 6] } } "
      "curriculum { stage { name: \"c\" } }",
      "overlay", overlay);
  overlay_message(base, overlay);
  EXPECT_EQ(base.seed(), 2u);  // scalar set
  EXPECT_EQ(base.name(), "base");  // unset: kept
  EXPECT_EQ(std::vector<int>(base.agent().actor_hidden().begin(), base.agent().actor_hidden().end()),
            std::vector<int>{32});  // list replaced, not appended
  EXPECT_EQ(base.agent().critic_hidden_size(), 1);  // list not in the overlay: kept
  EXPECT_DOUBLE_EQ(base.agent().gamma(), 0.9);  // sub-message merged
  ASSERT_EQ(base.env().normalizer().std_size(), 2);  // nested list replaced
  EXPECT_EQ(base.env().normalizer().std(1), 6.0);
  EXPECT_EQ(base.env().normalizer().mean_size(), 2);  // its sibling kept
  ASSERT_EQ(base.curriculum().stage_size(), 1);  // repeated messages replaced
  EXPECT_EQ(base.curriculum().stage(0).name(), "c");
  // Onto an empty base, the overlay comes over whole.
  config::Experiment empty;
  overlay_message(empty, overlay);
  EXPECT_EQ(empty.SerializeAsString(), overlay.SerializeAsString());
  config::Airframe other;
  EXPECT_THROW(overlay_message(base, other), ConfigError);
}

TEST(Config, SetSnippetsApplyInOrder) {
  const auto e = resolve_experiment("seed: 3", "t", {"seed: 4", "seed: 5 sim { model: ROTOR }"});
  EXPECT_EQ(e.seed(), 5u);
  EXPECT_EQ(e.sim().model(), config::Sim::ROTOR);
}

TEST(Config, PresetAppliedUnderUserAirframeFields) {
  const auto cf = resolve_experiment("sim { airframe { preset: \"crazyflie2\" } }", "t");
  EXPECT_DOUBLE_EQ(cf.sim().airframe().mass(), 0.027);
  EXPECT_DOUBLE_EQ(cf.sim().airframe().rotor().ixx(), 1.395e-5);
  const auto heavy = resolve_experiment("sim { airframe { preset: \"crazyflie2\" mass: 0.03 } }", "t");
  EXPECT_DOUBLE_EQ(heavy.sim().airframe().mass(), 0.03);
  EXPECT_DOUBLE_EQ(heavy.sim().airframe().rotor().ixx(), 1.395e-5);
  const auto set = resolve_experiment("", "t", {"sim { airframe { rotor { att_p: 12.5 } } }"});
  EXPECT_DOUBLE_EQ(set.sim().airframe().rotor().att_p(), 12.5);
  EXPECT_DOUBLE_EQ(set.sim().airframe().mass(), 0.1);
}

TEST(Config, ErrorsNameTheField) {
  EXPECT_NE(error_of("sim { airframe { mass: -1 } }").find("sim.airframe.mass: must be > 0 (got -1)"), std::string::npos);
  EXPECT_NE(error_of("sim { dt: 0 }").find("sim.dt: must be > 0"), std::string::npos);
  EXPECT_NE(error_of("sim { substeps: 0 }").find("sim.substeps: must be >= 1"), std::string::npos);
  EXPECT_NE(error_of("pid { max_tilt: 2 }").find("pid.max_tilt: must be <= 1.57"), std::string::npos);
  EXPECT_NE(error_of("curriculum { stage { min_waypoints: 3 max_waypoints: 2 } }").find("curriculum.stage[0].min_waypoints"),
            std::string::npos);
  EXPECT_NE(error_of("curriculum { stage { payload { lo: 2 hi: 1 } } }").find("curriculum.stage[0].payload: lo must be <= hi"),
            std::string::npos);
  EXPECT_NE(error_of("curriculum { start_stage: 9 }").find("curriculum.start_stage"), std::string::npos);
  EXPECT_NE(error_of("arm: PAPER env { normalizer { mean: 1 std: 1 } }").find("env.normalizer: mean and std must have 13"),
            std::string::npos);
  // The Skyforge arm observes the last action too: 16 entries (19 with the fine-scale error).
  EXPECT_NE(error_of("env { normalizer { mean: 1 std: 1 } }")
                .find("env.normalizer: mean and std must have " + std::to_string(observation_dim(default_experiment().env()))),
            std::string::npos);
  EXPECT_NE(error_of("sim { airframe { preset: \"nope\" } }").find("unknown preset 'nope'"), std::string::npos);
  EXPECT_NE(error_of("env { task { fixed_start { z: 0.05 } } }").find("env.task.fixed_start.z"), std::string::npos);
}

TEST(Config, ParseErrorsHaveLineAndColumn) {
  const std::string e1 = error_of("seed: 1\nsim { no_such_field: 3 }");
  EXPECT_NE(e1.find("test.pbtxt:2:"), std::string::npos) << e1;
  EXPECT_NE(e1.find("no_such_field"), std::string::npos) << e1;
  const std::string e2 = error_of("sim { dt: \"fast\" }");
  EXPECT_NE(e2.find("test.pbtxt:1:"), std::string::npos) << e2;
  EXPECT_NE(error_of("sim { dt: nan }").find("sim.dt: must be finite"), std::string::npos);
  EXPECT_NE(error_of("sim {").find("test.pbtxt:1:"), std::string::npos);
}

TEST(Config, LoadFromFileAndMissingFile) {
  const std::string path = ::testing::TempDir() + "/skyforge_cfg_test.pbtxt";
  {
    std::ofstream f(path);
    f << "# comment\nname: \"file\"\nsim { model: ROTOR }\n";
  }
  const auto e = load_experiment(path);
  EXPECT_EQ(e.name(), "file");
  EXPECT_EQ(e.sim().model(), config::Sim::ROTOR);
  std::remove(path.c_str());
  EXPECT_THROW(load_experiment("/nonexistent/skyforge.pbtxt"), ConfigError);
}

TEST(Config, TextRoundTrip) {
  const auto e = default_experiment();
  config::Experiment back;
  parse_text_config(to_text(e), "dump", back);
  EXPECT_EQ(back.SerializeAsString(), e.SerializeAsString());
}

}  // namespace
}  // namespace skyforge
