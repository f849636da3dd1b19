// Checkpoints of the single-process trainer: a run stopped, written to disk, read back into a
// fresh Trainer and continued ends in exactly the state of the run that never stopped (the
// whole TrainerCheckpoint compared byte for byte: networks, targets, Adam moments, RNGs,
// environments, noise, replay contents and priorities, normaliser, curriculum, counters).
// And every way a checkpoint can be wrong is refused with an error that says which.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"

namespace skyforge::learner {
namespace {

// Everything stateful switched on: prioritized replay, running normaliser, curriculum that
// promotes (threshold 0), wind/noise/payload stages, OU noise (TD3's default), short episodes.
config::Experiment cfg_all(const std::string& extra = "") {
  // The paper arm (its curriculum promotes on training episodes, so promotions happen inside
  // the Trainer); the Skyforge arm's state is covered by cfg_skyforge below.
  return resolve_experiment(
      "arm: PAPER agent { actor_hidden: [32, 32] critic_hidden: [32, 32] batch_size: 32 } "
      "trainer { num_envs: 4 } replay { min_size_to_sample: 200 prioritized: true capacity: 1500 } "
      "normalization { mode: RUNNING } curriculum { enabled: true window: 3 promote_success_rate: 0 } "
      "env { task { time_limit_per_waypoint: 0.3 } }",
      "resume", {extra});
}

// The Skyforge arm with its stateful parts on: evaluation-gated curriculum (its count of passing
// evaluations lives in the checkpoint), earlier stages mixed in (start at C3), start velocities,
// extrusion from the first waypoint, the settled-arrival hold, last action observed, mirror
// augmentation (draws from the sampling stream) and the twin critics on two threads.
config::Experiment cfg_skyforge() {
  return resolve_experiment(
      "arm: SKYFORGE agent { actor_hidden: [32, 32] critic_hidden: [32, 32] batch_size: 32 threads: 2 "
      "mirror_augmentation: true } trainer { num_envs: 4 } replay { min_size_to_sample: 200 capacity: 1500 } "
      "normalization { mode: RUNNING } curriculum { start_stage: 2 earlier_stage_fraction: 0.5 promote_evals: 2 } "
      "env { task { time_limit_per_waypoint: 0.6 } }",
      "resume");
}

std::string bytes(const google::protobuf::MessageLite& m) {
  std::string s;
  m.SerializeToString(&s);
  return s;
}

std::filesystem::path temp_dir() {
  auto d = std::filesystem::temp_directory_path() / ("skyforge_resume_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

TEST(TrainerResume, ResumedRunMatchesUninterruptedBitForBit) {
  const auto cfg = cfg_all();
  const int total = 700, split = 330;  // past min size, past ring wrap (1500 < 2800), promotions
  Trainer straight(cfg);
  for (int i = 0; i < total; ++i) straight.iterate();
  ASSERT_GT(straight.counters().promotions, 0u);
  ASSERT_GT(straight.counters().updates, 0u);

  const auto dir = temp_dir();
  const std::string path = (dir / "state.ckpt").string();
  {
    Trainer first(cfg);
    for (int i = 0; i < split; ++i) first.iterate();
    write_checkpoint(path, "trainer", first.save_checkpoint());
  }
  config::TrainerCheckpoint loaded;
  read_checkpoint(path, "trainer", loaded);
  Trainer resumed(cfg);
  resumed.restore_checkpoint(loaded);
  for (int i = split; i < total; ++i) resumed.iterate();

  EXPECT_EQ(resumed.counters().env_steps, straight.counters().env_steps);
  EXPECT_EQ(resumed.counters().updates, straight.counters().updates);
  EXPECT_EQ(resumed.counters().episodes, straight.counters().episodes);
  EXPECT_EQ(resumed.counters().stage, straight.counters().stage);
  const auto a = straight.save_checkpoint(), b = resumed.save_checkpoint();
  // (Compared as booleans: a failure must not print megabytes of binary.)
  EXPECT_TRUE(bytes(a.agent()) == bytes(b.agent())) << "agent state differs";
  EXPECT_TRUE(bytes(a.replay()) == bytes(b.replay())) << "replay contents differ";
  EXPECT_TRUE(bytes(a.env()) == bytes(b.env())) << "environment state differs";
  EXPECT_TRUE(bytes(a.noise()) == bytes(b.noise())) << "exploration noise differs";
  EXPECT_TRUE(bytes(a) == bytes(b)) << "some part of the trainer state differs after resuming";
  std::filesystem::remove_all(dir);
}

TEST(TrainerResume, SkyforgeArmResumedRunMatchesUninterruptedBitForBit) {
  const auto cfg = cfg_skyforge();
  ASSERT_EQ(cfg.curriculum().gate(), config::Curriculum::EVALUATION);
  const int total = 600, split = 290, promote_at = 450;
  // One passing evaluation of C3 before the split and one after it: the second promotes to C4
  // only if the first was carried over in the checkpoint.
  EvalSummary pass;
  pass.stage = 2;
  pass.success_rate = 1.0;
  auto run = [&](Trainer& t, int from, int to) {
    for (int i = from; i < to; ++i) {
      if (i == split - 1 || i == promote_at) t.record_evaluation(pass);
      t.iterate();
    }
  };
  Trainer straight(cfg);
  run(straight, 0, total);
  ASSERT_EQ(straight.counters().stage, 3);
  ASSERT_EQ(straight.counters().promotions, 1u);
  ASSERT_GT(straight.counters().updates, 0u);

  const auto dir = temp_dir();
  const std::string path = (dir / "skyforge.ckpt").string();
  {
    Trainer first(cfg);
    run(first, 0, split);
    ASSERT_EQ(first.counters().stage, 2);
    const auto ckpt = first.save_checkpoint();
    EXPECT_EQ(ckpt.curriculum().evals_passed(), 1);
    write_checkpoint(path, "trainer", ckpt);
  }
  config::TrainerCheckpoint loaded;
  read_checkpoint(path, "trainer", loaded);
  Trainer resumed(cfg);
  resumed.restore_checkpoint(loaded);
  run(resumed, split, total);
  EXPECT_EQ(resumed.counters().stage, 3);
  EXPECT_EQ(resumed.counters().env_steps, straight.counters().env_steps);
  EXPECT_EQ(resumed.counters().updates, straight.counters().updates);
  EXPECT_EQ(resumed.counters().episodes, straight.counters().episodes);
  const auto a = straight.save_checkpoint(), b = resumed.save_checkpoint();
  EXPECT_TRUE(bytes(a.agent()) == bytes(b.agent())) << "agent state differs";
  EXPECT_TRUE(bytes(a.env()) == bytes(b.env())) << "environment state differs";
  EXPECT_TRUE(bytes(a) == bytes(b)) << "some part of the trainer state differs after resuming";
  std::filesystem::remove_all(dir);
}

TEST(TrainerResume, WithoutReplayContentsTheRunContinues) {
  const auto cfg = cfg_all();
  Trainer first(cfg);
  for (int i = 0; i < 300; ++i) first.iterate();
  const auto ckpt = first.save_checkpoint(/*with_replay=*/false);
  EXPECT_FALSE(ckpt.has_replay());
  Trainer resumed(cfg);
  resumed.restore_checkpoint(ckpt);
  EXPECT_EQ(resumed.counters().replay_size, 0u);
  const auto updates = resumed.counters().updates;
  for (int i = 0; i < 100; ++i) resumed.iterate();
  EXPECT_GT(resumed.counters().updates, updates);  // refilled past the minimum and trains
}

TEST(TrainerResume, CorruptTruncatedForeignAndMismatchedFilesAreRefused) {
  const auto cfg = cfg_all();
  Trainer t(cfg);
  for (int i = 0; i < 80; ++i) t.iterate();
  const std::string good = seal_checkpoint("trainer", t.save_checkpoint());
  auto refuse = [](const std::string& bytes, const std::string& kind, const std::string& why) {
    config::TrainerCheckpoint c;
    try {
      open_checkpoint(bytes, kind, c, "file");
      ADD_FAILURE() << "accepted a file that should fail with: " << why;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  std::string flipped = good;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x10);
  refuse(flipped, "trainer", "checksum mismatch");
  refuse(good.substr(0, good.size() / 3), "trainer", "not a Skyforge checkpoint");
  refuse("", "trainer", "empty file");
  refuse("definitely not protobuf \xff\xff\xff", "trainer", "not a Skyforge checkpoint");
  refuse(good, "replay", "a 'trainer' checkpoint, expected a 'replay' one");
  {
    config::CheckpointFile f;
    ASSERT_TRUE(f.ParseFromString(good));
    f.set_schema_version(99);
    refuse(bytes(f), "trainer", "schema version 99");
  }

  // A checkpoint of another architecture / algorithm / batch of environments.
  auto restore_into = [&](const config::Experiment& other, const std::string& why) {
    config::TrainerCheckpoint c;
    open_checkpoint(good, "trainer", c, "file");
    Trainer u(other);
    try {
      u.restore_checkpoint(c);
      ADD_FAILURE() << "restored into a mismatched trainer; expected: " << why;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  restore_into(cfg_all("agent { actor_hidden: [16, 16] }"), "agent.actor");
  restore_into(cfg_all("agent { algorithm: DDPG }"), "this run trains DDPG");
  restore_into(cfg_all("trainer { num_envs: 2 }"), "this run has 2");

  // The config check names the field that differs, and lets run-length settings change.
  EXPECT_NO_THROW(check_resume_config(cfg, cfg_all("trainer { total_steps: 5 max_wall_time_s: 3 }")));
  try {
    check_resume_config(cfg, cfg_all("agent { critic_lr: 0.5 }"));
    ADD_FAILURE() << "a changed learning rate was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("critic_lr"), std::string::npos) << e.what();
  }
}

TEST(CheckpointRotation, KeepsTheNewestK) {
  const auto dir = temp_dir() / "rot";
  std::filesystem::create_directories(dir);
  CheckpointRotation rot(dir, "state_", 2);
  for (std::uint64_t n : {5u, 100u, 20u}) {
    write_file_atomic(rot.path(n), "x");
    rot.prune();
  }
  const auto left = rot.list();
  ASSERT_EQ(left.size(), 2u);
  EXPECT_EQ(left[0].first, 20u);
  EXPECT_EQ(left[1].first, 100u);
  EXPECT_EQ(resolve_resume_path(dir.string(), "state_"), rot.path(100));
  EXPECT_THROW(resolve_resume_path((dir / "nope").string(), "state_"), CheckpointError);
  EXPECT_FALSE(std::filesystem::exists(rot.path(100) + ".tmp"));
  std::filesystem::remove_all(dir.parent_path());
}

// A crash that corrupts the newest checkpoint of a directory costs one checkpoint, not the run;
// a file named explicitly is never swapped for another.
TEST(CheckpointRotation, ResumeFallsBackFromACorruptNewestCheckpoint) {
  const auto dir = temp_dir() / "fallback" / "checkpoints";
  std::filesystem::create_directories(dir);
  CheckpointRotation rot(dir, "learner_", 3);
  config::RngState a, b, c;
  a.set_spare(1);
  b.set_spare(2);
  c.set_spare(3);
  write_checkpoint(rot.path(10), "learner", a);
  write_checkpoint(rot.path(20), "learner", b);
  write_checkpoint(rot.path(30), "learner", c);
  std::string bytes = read_file(rot.path(30));
  bytes[bytes.size() / 2] ^= 0x01;  // one flipped bit in the newest
  write_file_atomic(rot.path(30), bytes);
  write_file_atomic(rot.path(20), bytes.substr(0, 5));  // the one before it torn

  config::RngState got;
  EXPECT_EQ(read_resume_checkpoint(dir.parent_path().string(), "learner_", "learner", got), rot.path(10));
  EXPECT_EQ(got.spare(), 1.0);
  EXPECT_THROW(read_resume_checkpoint(rot.path(30), "learner_", "learner", got), CheckpointError);
  EXPECT_THROW(read_resume_checkpoint(rot.path(10), "learner_", "trainer", got), CheckpointError);  // wrong kind

  std::filesystem::remove(rot.path(10));
  try {
    read_resume_checkpoint(dir.string(), "learner_", "learner", got);
    ADD_FAILURE() << "a directory of corrupt checkpoints was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("no usable"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir.parent_path().parent_path());
}

// A small payload for the envelope tests.
config::RngState small_state(std::uint64_t word, double spare) {
  config::RngState st;
  for (std::uint64_t w : {std::uint64_t{1}, word, std::uint64_t{3}, std::uint64_t{4}}) st.add_s(w);
  st.set_spare(spare);
  return st;
}

// A checkpoint streamed in pieces is byte for byte the one write_checkpoint writes, and one
// whose pieces do not add up to the announced size never appears at its path.
TEST(SealedFileWriter, WritesWhatWriteCheckpointWrites) {
  const auto dir = temp_dir() / "sealed";
  std::filesystem::create_directories(dir);
  const config::RngState st = small_state(0xFFFFFFFFFFull, 0.25);
  const std::string payload = st.SerializeAsString();
  write_checkpoint((dir / "a.ckpt").string(), "replay", st);
  {
    SealedFileWriter w((dir / "b.ckpt").string(), "replay", payload.size());
    w.write(payload.substr(0, 7));
    w.write(payload.substr(7));
    w.commit();
  }
  EXPECT_EQ(read_file((dir / "a.ckpt").string()), read_file((dir / "b.ckpt").string()));
  EXPECT_EQ(crc32c_extend(crc32c(payload.substr(0, 7)), payload.substr(7)), crc32c(payload));
  config::RngState back;
  read_checkpoint((dir / "b.ckpt").string(), "replay", back);
  EXPECT_EQ(back.spare(), 0.25);

  {
    SealedFileWriter w((dir / "c.ckpt").string(), "replay", payload.size());
    w.write(payload.substr(1));
    EXPECT_THROW(w.commit(), CheckpointError);  // one byte short
    EXPECT_THROW(w.write("xy"), CheckpointError);  // now one byte long
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "c.ckpt"));
  EXPECT_FALSE(std::filesystem::exists(dir / "c.ckpt.tmp"));
  std::string key = length_delimited_key(18, 300);
  EXPECT_EQ(key, std::string("\x92\x01\xAC\x02", 4));  // field 18, wire type 2; varint 300
  EXPECT_EQ(varint_size(127), 1u);
  EXPECT_EQ(varint_size(128), 2u);
  std::filesystem::remove_all(dir.parent_path());
}

// The streaming reader checks what read_checkpoint checks (kind, schema, CRC) in one pass and
// then gives the payload as a stream, as many times as asked.
TEST(SealedFileReader, ChecksTheEnvelopeAndStreamsThePayload) {
  const auto dir = temp_dir() / "reader";
  std::filesystem::create_directories(dir);
  const config::RngState st = small_state(7, 1.5);
  const std::string path = (dir / "a.ckpt").string();
  write_checkpoint(path, "replay", st);
  const SealedFileReader r(path, "replay");
  EXPECT_EQ(r.payload_size(), st.ByteSizeLong());
  for (int pass = 0; pass < 2; ++pass) {
    config::RngState back;
    r.payload([&](google::protobuf::io::CodedInputStream& in) { return back.MergePartialFromCodedStream(&in); });
    EXPECT_EQ(back.SerializeAsString(), st.SerializeAsString()) << pass;
  }
  auto refused = [&](const std::string& p, std::string_view kind, const char* why) {
    try {
      SealedFileReader bad(p, kind);
      ADD_FAILURE() << "accepted: " << why;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  refused(path, "learner", "another kind");
  std::string bytes = read_file(path);
  bytes[bytes.size() - 8] ^= 0x10;  // in the payload
  write_file_atomic((dir / "flip.ckpt").string(), bytes);
  refused((dir / "flip.ckpt").string(), "replay", "a flipped bit");
  write_file_atomic((dir / "torn.ckpt").string(), read_file(path).substr(0, 12));
  refused((dir / "torn.ckpt").string(), "replay", "a torn file");
  refused((dir / "none.ckpt").string(), "replay", "no file");
  std::filesystem::remove_all(dir.parent_path());
}

TEST(Crc32c, KnownVector) {
  EXPECT_EQ(crc32c("123456789"), 0xE3069283u);  // the standard CRC-32C check value
  EXPECT_EQ(crc32c(""), 0u);
}

TEST(Crc32c, MatchesTheBitwiseDefinitionAtEveryLength) {
  // Bitwise reflected CRC-32C: the definition, against the table / SSE4.2 paths.
  auto reference = [](std::string_view b) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (unsigned char ch : b) {
      c ^= ch;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
    }
    return c ^ 0xFFFFFFFFu;
  };
  Rng rng(3);
  std::string data(300, '\0');
  for (char& ch : data) ch = static_cast<char>(rng.uniform_index(256));
  for (std::size_t off : {0u, 1u, 3u})
    for (std::size_t len = 0; len + off <= data.size(); len += 7) {
      const std::string_view v(data.data() + off, len);
      ASSERT_EQ(crc32c(v), reference(v)) << "offset " << off << " length " << len;
    }
}

}  // namespace
}  // namespace skyforge::learner
