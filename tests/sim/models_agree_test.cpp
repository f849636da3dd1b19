// The guidance and rotor models agree on slow manoeuvres: the same PID, flying gently to the
// same waypoints, traces nearly the same path in both when their attitude loops are as fast.
#include <gtest/gtest.h>

#include <cstdio>

#include "skyforge/sim/env.h"
#include "skyforge/sim/pid.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

std::vector<Vec3> path(const std::string& model) {
  // The rotor model's flight stack at a 33 ms attitude response, near the guidance model's PD
  // (the default, PX4's 154 ms, lags it by design: docs/SIMULATOR.md).
  const auto cfg = testing::experiment({testing::model_snippet(model), "pid { max_speed: 0.5 max_tilt: 0.2 }",
                                        "sim { airframe { rotor { att_p: 30 } } }"});
  Environment env(cfg, 1);
  PidController pid(cfg.pid(), env.model());
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1);
  opt.waypoints = {Vec3(1, 0.5, 1.5), Vec3(0, 1, 1)};
  env.reset(1, opt);
  std::vector<Vec3> out;
  StepResult r;
  while (!r.done()) {
    r = env.step(pid.act(env.observation()));
    out.push_back(env.state().vehicle.position);
  }
  EXPECT_EQ(r.end, EpisodeEnd::kSuccess) << model;
  return out;
}

TEST(ModelsAgree, SlowManoeuvre) {
  const auto g = path("guidance"), r = path("rotor");
  const std::size_t n = std::min(g.size(), r.size());
  ASSERT_GT(n, 300u);
  double worst = 0;
  for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, (g[i] - r[i]).norm());
  std::printf("guidance vs rotor: %zu vs %zu steps, max position difference %.4f m\n", g.size(), r.size(), worst);
  EXPECT_LT(worst, 0.05);
}

}  // namespace
}  // namespace skyforge::sim
