#include "skyforge/learner/run_dir.h"

#include <system_error>

#include "skyforge/common/config.h"

namespace skyforge::learner {
namespace fs = std::filesystem;

namespace {

bool non_empty_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && fs::directory_iterator(p, ec) != fs::directory_iterator();
}

}  // namespace

std::vector<std::string> run_files_in(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const char* f : {"metrics.csv", "episodes.csv", "eval.csv"})
    if (fs::exists(dir / f, ec)) found.emplace_back(f);
  for (const char* d : {"checkpoints", "replay"})
    if (non_empty_dir(dir / d)) found.push_back(std::string(d) + "/");
  return found;
}

void prepare_run_dir(const fs::path& dir, RunDirUse use) {
  if (use == RunDirUse::kFresh) {
    const auto held = run_files_in(dir);
    if (!held.empty()) {
      std::string list;
      for (const auto& f : held) list += (list.empty() ? "" : ", ") + f;
      throw ConfigError("run directory " + dir.string() + " already holds a run (" + list +
                        "): pass --resume to continue it, --overwrite to replace it, or another --run-dir");
    }
  }
  if (use == RunDirUse::kOverwrite) {
    std::error_code ec;
    for (const char* f : {"config.pbtxt", "metrics.csv", "episodes.csv", "eval.csv"}) fs::remove(dir / f, ec);
    for (const char* d : {"checkpoints", "replay", "monitor", "logs", "eval"}) {
      fs::remove_all(dir / d, ec);
      if (ec) throw ConfigError("--overwrite: cannot remove " + (dir / d).string() + ": " + ec.message());
    }
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw ConfigError("cannot create run directory " + dir.string() + ": " + ec.message());
}

fs::path fresh_run_dir(const fs::path& base, std::time_t utc) {
  std::tm tm{};
  gmtime_r(&utc, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  std::error_code ec;
  fs::create_directories(base, ec);
  if (ec) throw ConfigError("cannot create " + base.string() + ": " + ec.message());
  fs::path dir;
  for (int n = 1;; ++n) {
    const std::string name = n == 1 ? std::string(stamp) : std::string(stamp) + "-" + std::to_string(n);
    dir = base / name;
    if (fs::create_directory(dir, ec)) break;  // atomic: two runs starting together get two names
    if (ec) throw ConfigError("cannot create run directory " + dir.string() + ": " + ec.message());
  }
  // base/latest -> <name>, replaced atomically (a new link renamed over the old one).
  const fs::path tmp = base / (".latest." + dir.filename().string());
  fs::remove(tmp, ec);
  fs::create_directory_symlink(dir.filename(), tmp, ec);
  if (!ec) fs::rename(tmp, base / "latest", ec);
  if (ec) throw ConfigError("cannot point " + (base / "latest").string() + " at " + dir.string() + ": " + ec.message());
  return dir;
}

fs::path resolve_run_dir(const fs::path& p) {
  std::error_code ec;
  if (fs::is_symlink(p / "latest", ec) && !fs::exists(p / "checkpoints", ec)) return p / "latest";
  return p;
}

}  // namespace skyforge::learner
