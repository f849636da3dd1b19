// dds_foxglove_scene: the monitor's Foxglove messages (monitor/include/skyforge/monitor/foxglove_scene.h and the
// protocol frames of foxglove_server.h) parse as JSON with the fields Foxglove's schemas name:
// a print's design, bead (one colour per vertex, green on the reference, red at 10 mm) and lost
// material; a flight's path and its targets once each; the numbers channels; the messageData
// frame's byte layout.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "skyforge/monitor/foxglove_scene.h"

namespace skyforge::monitor {
namespace {

using google::protobuf::Struct;
using google::protobuf::Value;

Struct parse(const std::string& json) {
  Struct s;
  EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(json, &s).ok()) << json.substr(0, 400);
  return s;
}
const Value& field(const Struct& s, const char* name) { return s.fields().at(name); }

// n points along x; the reference sits `err` metres beside the tip in y.
msg::Evaluation evaluation(std::size_t n, bool print, double err) {
  msg::Evaluation e;
  e.stage(3);
  e.stage_name("print_box");
  e.success_rate(0.5);
  for (std::size_t i = 0; i < n; ++i) {
    const auto x = static_cast<float>(0.01 * static_cast<double>(i));
    const float target_x = print ? x : (i < n / 2 ? 1.0f : 2.0f);
    for (float v : {0.1f * static_cast<float>(i), x, 0.0f, 1.0f, target_x, static_cast<float>(err), 1.0f})
      e.trajectory().push_back(v);
  }
  e.trajectory_points(static_cast<std::uint32_t>(n));
  e.print(print);
  if (print)
    for (std::size_t i = 0; i < n; ++i) e.bead().push_back(i < 2 ? 0 : i == 5 ? 1 : 2);
  return e;
}

TEST(FoxgloveScene, PrintShowsDesignBeadAndLostMaterial) {
  const auto e = evaluation(10, true, 0.010);
  const Struct s = parse(scene_update_json(e, 1'700'000'000'123'456'789ull));
  const auto& entity = field(s, "entities").list_value().values(0).struct_value();
  EXPECT_EQ(field(entity, "frame_id").string_value(), "world");
  EXPECT_EQ(field(field(entity, "timestamp").struct_value(), "sec").number_value(), 1'700'000'000);
  EXPECT_EQ(field(field(entity, "timestamp").struct_value(), "nsec").number_value(), 123'456'789);
  const auto& lines = field(entity, "lines").list_value();
  ASSERT_EQ(lines.values_size(), 3);  // the tip's path, the design, the bead
  const auto& design = lines.values(1).struct_value();
  EXPECT_EQ(field(design, "type").number_value(), 2);
  EXPECT_EQ(field(design, "points").list_value().values_size(), 2 * 7);  // extruding pairs (2,3) .. (8,9)
  const auto& bead = lines.values(2).struct_value();
  // Laid at both ends: pairs (2,3), (3,4), (6,7), (7,8), (8,9); one colour per vertex.
  EXPECT_EQ(field(bead, "points").list_value().values_size(), 10);
  ASSERT_EQ(field(bead, "colors").list_value().values_size(), 10);
  const auto& c = field(bead, "colors").list_value().values(0).struct_value();
  EXPECT_NEAR(field(c, "r").number_value(), 1.0, 1e-6);  // 10 mm off: red
  EXPECT_NEAR(field(c, "g").number_value(), 0.0, 1e-6);
  EXPECT_EQ(field(entity, "spheres").list_value().values_size(), 1);  // point 5: material lost

  const Struct on = parse(scene_update_json(evaluation(10, true, 0.0), 0));
  const auto& on_bead = field(field(on, "entities").list_value().values(0).struct_value(), "lines").list_value().values(2);
  const auto& green = field(on_bead.struct_value(), "colors").list_value().values(0).struct_value();
  EXPECT_NEAR(field(green, "g").number_value(), 1.0, 1e-6);
}

TEST(FoxgloveScene, FlightShowsPathAndEachTargetOnce) {
  const Struct s = parse(scene_update_json(evaluation(20, false, 0.0), 5));
  const auto& entity = field(s, "entities").list_value().values(0).struct_value();
  const auto& lines = field(entity, "lines").list_value();
  ASSERT_EQ(lines.values_size(), 1);
  EXPECT_EQ(field(lines.values(0).struct_value(), "points").list_value().values_size(), 20);
  EXPECT_EQ(field(entity, "spheres").list_value().values_size(), 2);
  const Struct poses = parse(poses_in_frame_json(evaluation(20, false, 0.0), 5));
  EXPECT_EQ(field(poses, "poses").list_value().values_size(), 20);
  EXPECT_EQ(field(poses, "frame_id").string_value(), "world");
}

TEST(FoxgloveScene, NumbersAndChannels) {
  msg::LearnerStats l;
  l.stage(2);
  l.recent_success(0.75);
  l.env_steps(1234);
  const Struct t = parse(training_json(l));
  EXPECT_EQ(field(t, "stage").number_value(), 2);
  EXPECT_EQ(field(t, "recent_success").number_value(), 0.75);
  EXPECT_EQ(field(t, "env_steps").number_value(), 1234);
  const Struct e = parse(evaluation_summary_json(evaluation(3, false, 0)));
  EXPECT_EQ(field(e, "success_rate").number_value(), 0.5);
  const auto channels = derived_channels(1001);
  ASSERT_EQ(channels.size(), 4u);
  for (const auto& c : channels) {
    parse(c.schema);  // every schema is JSON
    EXPECT_EQ(c.encoding, "json");
  }
  EXPECT_EQ(channels[0].schema_name, "foxglove.SceneUpdate");
  EXPECT_EQ(channels[3].id, 1004u);
  const Struct adv = parse(advertise_json(channels));
  EXPECT_EQ(field(adv, "op").string_value(), "advertise");
  EXPECT_EQ(field(adv, "channels").list_value().values_size(), 4);
  EXPECT_EQ(field(parse(server_info_json("m", "1")), "op").string_value(), "serverInfo");
  EXPECT_EQ(field(parse(status_json(1, "a \"quoted\" word")), "message").string_value(), "a \"quoted\" word");
}

TEST(FoxgloveScene, MessageDataFrameLayout) {
  const std::string f = message_data_frame(0x01020304u, 0x1122334455667788ull, "abc");
  ASSERT_EQ(f.size(), 16u);
  EXPECT_EQ(f[0], 0x01);
  EXPECT_EQ(f.substr(1, 4), std::string("\x04\x03\x02\x01", 4));
  EXPECT_EQ(f.substr(5, 8), std::string("\x88\x77\x66\x55\x44\x33\x22\x11", 8));
  EXPECT_EQ(f.substr(13), "abc");
}

}  // namespace
}  // namespace skyforge::monitor
