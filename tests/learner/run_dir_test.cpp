// Run directories never mix: a directory holding a run is refused, replaced only on
// --overwrite (and then only the trainer's files go), and fresh directories get unique names
// with a latest link.
#include "skyforge/learner/run_dir.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <fstream>

#include "skyforge/common/config.h"

namespace fs = std::filesystem;
using namespace skyforge::learner;

namespace {

struct TmpDir {
  fs::path p = fs::temp_directory_path() / ("skyforge_run_dir_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TmpDir() { fs::remove_all(p); fs::create_directories(p); }
  ~TmpDir() { fs::remove_all(p); }
};

void touch(const fs::path& f) {
  fs::create_directories(f.parent_path());
  std::ofstream(f) << "x\n";
}

}  // namespace

TEST(RunDir, EmptyOrMissingHoldsNoRun) {
  TmpDir t;
  EXPECT_TRUE(run_files_in(t.p).empty());
  EXPECT_TRUE(run_files_in(t.p / "nope").empty());
  touch(t.p / "train.log");                 // a caller's own log is not a run
  fs::create_directories(t.p / "checkpoints");  // nor an empty folder
  EXPECT_TRUE(run_files_in(t.p).empty());
  EXPECT_NO_THROW(prepare_run_dir(t.p / "new", RunDirUse::kFresh));
  EXPECT_TRUE(fs::is_directory(t.p / "new"));
}

TEST(RunDir, HeldRunIsRefusedNamingTheWayOut) {
  TmpDir t;
  touch(t.p / "metrics.csv");
  touch(t.p / "checkpoints" / "learner_10.ckpt");
  EXPECT_EQ(run_files_in(t.p), (std::vector<std::string>{"metrics.csv", "checkpoints/"}));
  try {
    prepare_run_dir(t.p, RunDirUse::kFresh);
    FAIL() << "a directory holding a run was accepted";
  } catch (const skyforge::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("metrics.csv, checkpoints/"), std::string::npos) << what;
    EXPECT_NE(what.find("--resume"), std::string::npos) << what;
    EXPECT_NE(what.find("--overwrite"), std::string::npos) << what;
  }
  EXPECT_TRUE(fs::exists(t.p / "metrics.csv"));  // refused: nothing touched
  EXPECT_NO_THROW(prepare_run_dir(t.p, RunDirUse::kResume));
  EXPECT_TRUE(fs::exists(t.p / "checkpoints" / "learner_10.ckpt"));
}

TEST(RunDir, OverwriteRemovesOnlyTheTrainersFiles) {
  TmpDir t;
  for (const char* f : {"config.pbtxt", "metrics.csv", "episodes.csv", "eval.csv", "checkpoints/policy_final.pb",
                        "replay/replay_1.ckpt", "monitor/actors.csv", "logs/learner.log", "eval/x.csv"})
    touch(t.p / f);
  touch(t.p / "notes.txt");
  touch(t.p / "train.log");
  prepare_run_dir(t.p, RunDirUse::kOverwrite);
  EXPECT_TRUE(run_files_in(t.p).empty());
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(t.p)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"notes.txt", "train.log"}));
}

TEST(RunDir, FreshDirectoriesAreUniqueAndLatestFollows) {
  TmpDir t;
  const std::time_t when = 1797676800;  // 2026-12-19 10:40:00 UTC
  const fs::path a = fresh_run_dir(t.p / "runs" / "td3_small", when);
  const fs::path b = fresh_run_dir(t.p / "runs" / "td3_small", when);  // the same second
  EXPECT_EQ(a.filename(), "20261219-104000");
  EXPECT_EQ(b.filename(), "20261219-104000-2");
  const fs::path latest = t.p / "runs" / "td3_small" / "latest";
  ASSERT_TRUE(fs::is_symlink(latest));
  EXPECT_EQ(fs::read_symlink(latest), b.filename());  // relative: the tree can be moved
  EXPECT_EQ(resolve_run_dir(t.p / "runs" / "td3_small"), latest);
  EXPECT_EQ(resolve_run_dir(a), a);  // a run itself means itself
  EXPECT_FALSE(fs::exists(t.p / "runs" / "td3_small" / (".latest." + b.filename().string())));
}
