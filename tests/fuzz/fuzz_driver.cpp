// Stand-alone driver for the fuzz targets when libFuzzer is not used (gcc builds, CI):
//   fuzz_X [--mutations N] [--seed S] [FILE_OR_DIR...]
// runs every seed input and file, then N deterministic mutations of each (bit flips, byte
// overwrites, insertions, deletions, truncation, splices), and reports how many inputs ran.
// A crash, sanitizer report or uncaught exception fails the test.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "fuzz.h"
#include "skyforge/common/rng.h"

namespace {

void run(const std::string& s) {
  LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
}

std::string mutate(const std::string& in, const std::vector<std::string>& pool, skyforge::Rng& rng) {
  std::string s = in;
  const int edits = 1 + static_cast<int>(rng.uniform(0.0, 4.0));
  for (int e = 0; e < edits; ++e) {
    const auto pos = [&](std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng.uniform(0.0, 1.0) * n) % n; };
    switch (static_cast<int>(rng.uniform(0.0, 6.0))) {
      case 0:
        if (!s.empty()) s[pos(s.size())] ^= static_cast<char>(1 << static_cast<int>(rng.uniform(0.0, 8.0)));
        break;
      case 1:
        if (!s.empty()) s[pos(s.size())] = static_cast<char>(rng.uniform(0.0, 256.0));
        break;
      case 2:
        s.insert(pos(s.size() + 1), 1, static_cast<char>(rng.uniform(0.0, 256.0)));
        break;
      case 3:
        if (!s.empty()) s.erase(pos(s.size()), 1 + pos(8));
        break;
      case 4:
        s.resize(pos(s.size() + 1));
        break;
      default: {
        const std::string& o = pool[pos(pool.size())];
        if (!o.empty()) s.insert(pos(s.size() + 1), o.substr(pos(o.size()), 1 + pos(32)));
      }
    }
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  long mutations = 1000;
  std::uint64_t seed = 1;
  std::vector<std::string> pool = skyforge_fuzz_seeds();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mutations" && i + 1 < argc) {
      mutations = std::atol(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      namespace fs = std::filesystem;
      std::vector<fs::path> files;
      if (fs::is_directory(a)) {
        for (const auto& e : fs::recursive_directory_iterator(a))
          if (e.is_regular_file()) files.push_back(e.path());
      } else {
        files.emplace_back(a);
      }
      for (const auto& f : files) {
        std::ifstream in(f, std::ios::binary);
        if (!in) {
          std::fprintf(stderr, "fuzz driver: cannot read %s\n", f.c_str());
          return 2;
        }
        std::stringstream ss;
        ss << in.rdbuf();
        pool.push_back(ss.str());
      }
    }
  }
  if (pool.empty()) {
    std::fprintf(stderr, "fuzz driver: no seed inputs\n");
    return 2;
  }
  skyforge::Rng rng(seed);
  long ran = 0;
  for (const auto& s : pool) {
    run(s);
    ++ran;
  }
  for (const auto& s : std::vector<std::string>(pool)) {
    std::string cur = s;
    for (long m = 0; m < mutations; ++m) {
      cur = mutate(m % 16 == 0 ? s : cur, pool, rng);  // random walks that restart from the seed
      run(cur);
      ++ran;
    }
  }
  std::printf("fuzz driver: %ld inputs from %zu seeds, no crash\n", ran, pool.size());
  return 0;
}
