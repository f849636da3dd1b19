#include <gtest/gtest.h>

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

TEST(Config, DefaultsArePaperValues) {
  const config::Experiment e = default_experiment();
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
  EXPECT_TRUE(validate_experiment(e).empty());
}

TEST(Config, UserFieldsOverrideAndListsReplace) {
  const auto e = resolve_experiment(
      "seed: 42 sim { substeps: 4 } curriculum { stage { name: \"only\" } }", "t");
  EXPECT_EQ(e.seed(), 42u);
  EXPECT_EQ(e.sim().substeps(), 4u);
  EXPECT_DOUBLE_EQ(e.sim().dt(), 0.01);  // untouched default survives
  ASSERT_EQ(e.curriculum().stage_size(), 1);  // replaced, not appended
  EXPECT_EQ(e.curriculum().stage(0).name(), "only");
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
  const auto set = resolve_experiment("", "t", {"sim { airframe { rotor { att_kp: 123 } } }"});
  EXPECT_DOUBLE_EQ(set.sim().airframe().rotor().att_kp(), 123);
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
  EXPECT_NE(error_of("env { normalizer { mean: 1 std: 1 } }").find("env.normalizer: mean and std must have 13"),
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
