// The monitor's derived Foxglove channels (pure: messages in, JSON out), in Foxglove's
// well-known schemas so its panels show them without configuration:
//   skyforge/scene              foxglove.SceneUpdate  the newest evaluation's first trial in 3-D:
//                               a flight (path, targets) or a print (the design where it
//                               extrudes in grey, the bead coloured by the tip's error from green,
//                               0, to red, 10 mm and more; red spheres where material was lost)
//   skyforge/evaluation_poses   foxglove.PosesInFrame that trial's path as poses
//   skyforge/training           numbers for the Plot panel from LearnerStats (stage, recent
//                               success, return, error, env steps, updates)
//   skyforge/evaluation_summary numbers from each Evaluation (stage, success rate, mean error,
//                               crashes)
// Messages are JSON (encoding json); the schemas are JSON Schema (schemaEncoding jsonschema),
// written here for the fields these channels fill. Frame: "world" (ENU, metres).
#pragma once

#include <cstdint>
#include <string>

#include "skyforge/monitor/foxglove_server.h"
#include "skyforge/idl/skyforge.h"

namespace skyforge::monitor {

inline constexpr const char* kSceneTopic = "skyforge/scene";
inline constexpr const char* kPosesTopic = "skyforge/evaluation_poses";
inline constexpr const char* kTrainingTopic = "skyforge/training";
inline constexpr const char* kEvaluationSummaryTopic = "skyforge/evaluation_summary";

// The four derived channels (ids first_id ... first_id + 3, in the order above).
std::vector<FoxgloveChannel> derived_channels(std::uint32_t first_id);

std::string scene_update_json(const msg::Evaluation& e, std::uint64_t timestamp_ns);
std::string poses_in_frame_json(const msg::Evaluation& e, std::uint64_t timestamp_ns);
std::string training_json(const msg::LearnerStats& s);
std::string evaluation_summary_json(const msg::Evaluation& e);

}  // namespace skyforge::monitor
