// Which directory a training run writes to, so that two runs never mix in one folder.
//
// A directory "holds a run" when it has any file a trainer writes (metrics.csv, episodes.csv,
// eval.csv, or anything under checkpoints/ or replay/). Such a directory is continued only on
// --resume and replaced only on --overwrite; otherwise the run is refused before it writes
// anything. When neither --run-dir nor trainer.run_dir names one, each run gets a fresh
// directory runs/<name>/<UTC timestamp>, and runs/<name>/latest points at the newest, which is
// also where --resume with no directory looks. The same rules hold in deploy/launch.sh.
// Pure file-system code: the time is the caller's argument.
#pragma once

#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

namespace skyforge::learner {

enum class RunDirUse { kFresh, kResume, kOverwrite };

// The run files (relative names) in `dir`, empty when it holds no run or does not exist.
std::vector<std::string> run_files_in(const std::filesystem::path& dir);

// Makes `dir` ready for a run: kFresh refuses a directory that holds a run (ConfigError naming
// what it holds and the three ways out); kOverwrite removes the trainer's files and folders
// (config.pbtxt, the CSVs, checkpoints/, replay/, monitor/, logs/, eval/) and nothing else;
// kResume leaves it as it is. Creates the directory.
void prepare_run_dir(const std::filesystem::path& dir, RunDirUse use);

// A fresh run directory under `base` named after `utc` (YYYYmmdd-HHMMSS, "-2", "-3"... when
// taken), created, with base/latest re-pointed at it; returns its path.
std::filesystem::path fresh_run_dir(const std::filesystem::path& base, std::time_t utc);

// The directory a run path means: `p` itself, or p/latest when `p` is a base of timestamped
// runs (it has a latest link and no checkpoints/ of its own).
std::filesystem::path resolve_run_dir(const std::filesystem::path& p);

}  // namespace skyforge::learner
