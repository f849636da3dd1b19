// A run directory, as both trainers (skyforge_train and the distributed skyforge_learner) write
// it: config.pbtxt, metrics.csv, episodes.csv, eval.csv and checkpoints/policy_<tag>.pb (plus
// policy_latest.pb, and the state checkpoints <prefix><n>.ckpt that --resume reads). One writer so that plots and evaluation tools read one format.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <google/protobuf/message_lite.h>

#include "skyforge/common/csv.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/config/policy.pb.h"
#include "skyforge/learner/trainer.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::learner {

struct MetricsRow {
  std::uint64_t env_steps = 0, episodes = 0, updates = 0;
  int stage = 0;
  double recent_return = 0, recent_success = 0, recent_error = 0;
  UpdateStats update;
  std::uint64_t replay_size = 0;
  double wall_s = 0;
};

class RunRecorder {
 public:
  // Creates `dir` (and checkpoints/) and writes config.pbtxt and the CSV headers.
  RunRecorder(const std::string& dir, const config::Experiment& cfg);
  // Continues the run in `dir` from a checkpoint taken at `env_steps`: the CSVs keep their
  // rows up to that step (rows a crashed process wrote after its checkpoint are dropped, so
  // every step appears once) and new rows are appended.
  struct Resume {
    std::uint64_t env_steps = 0;
  };
  RunRecorder(const std::string& dir, const config::Experiment& cfg, Resume from);
  const std::string& dir() const { return dir_; }

  // One row each (CSV format: skyforge/common/csv.h). metrics() and eval() flush their rows
  // (and the episode rows) to the files; a failed write throws CsvError naming the file.
  void episode(std::uint64_t env_steps, const sim::EpisodeSummary& e, int actor = -1);
  void metrics(const MetricsRow& m);
  void eval(std::uint64_t env_steps, const EvalSummary& r, double wall_s);
  // Flushes and closes the CSV files, throwing CsvError if that fails (the destructor closes
  // them too, without reporting).
  void close();
  // Writes checkpoints/policy_<tag>.pb and policy_latest.pb atomically; returns the first path.
  std::string checkpoint(const config::PolicySnapshot& s, const std::string& tag);
  // Full training state: checkpoints/<prefix><number>.ckpt, atomically, keeping the newest
  // `keep` of that prefix; returns the path.
  std::string state_checkpoint(const google::protobuf::MessageLite& state, const std::string& kind,
                               const std::string& prefix, std::uint64_t number, std::size_t keep);

 private:
  std::string dir_;
  std::optional<CsvWriter> metrics_, episodes_, evals_;
  std::uint64_t episode_no_ = 0;
};

// "1.25M", "12.5k", "950"; "1h02m", "3m05s".
std::string format_count(double v);
std::string format_duration(double seconds);

}  // namespace skyforge::learner
