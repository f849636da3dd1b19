// bench_mcap: the MCAP writer and reader (monitor/include/skyforge/monitor/mcap.h), the cost of
// `skyforge_monitor --record` and `--replay` per message, on tmpfs-like files (the page cache):
// messages of the stats topics' size (~300 B) and of a transition batch's (~10 KB).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "skyforge/monitor/mcap.h"

namespace {

namespace fs = std::filesystem;
using skyforge::mcap::Writer;

fs::path bench_file() { return fs::temp_directory_path() / ("bench_mcap_" + std::to_string(::getpid()) + ".mcap"); }

void BM_mcap_write(benchmark::State& state) {
  const std::string data(static_cast<std::size_t>(state.range(0)), 'x');
  const auto path = bench_file();
  std::int64_t n = 0;
  for (auto _ : state) {
    state.PauseTiming();
    Writer w(path.string(), {});
    const auto schema = w.add_schema("skyforge::msg::X", "omgidl", "module skyforge { };");
    const auto ch = w.add_channel(schema, "skyforge/x", "cdr", {{"writer", "bench"}});
    state.ResumeTiming();
    for (std::uint32_t i = 0; i < 10000; ++i) w.write(ch, i, 1000 + i, 1000 + i, data);
    w.close();
    n += 10000;
  }
  fs::remove(path);
  state.SetItemsProcessed(n);
  state.SetBytesProcessed(n * state.range(0));
}
BENCHMARK(BM_mcap_write)->Arg(300)->Arg(10000)->Unit(benchmark::kMillisecond);

struct Count : skyforge::mcap::Visitor {
  std::uint64_t bytes = 0;
  void on_message(const skyforge::mcap::Message& m) override { bytes += m.data.size(); }
};

void BM_mcap_scan(benchmark::State& state) {
  const std::string data(static_cast<std::size_t>(state.range(0)), 'x');
  const auto path = bench_file();
  {
    Writer w(path.string(), {});
    const auto ch = w.add_channel(w.add_schema("skyforge::msg::X", "omgidl", "module skyforge { };"), "skyforge/x", "cdr", {});
    for (std::uint32_t i = 0; i < 10000; ++i) w.write(ch, i, 1000 + i, 1000 + i, data);
    w.close();
  }
  std::int64_t n = 0;
  for (auto _ : state) {
    Count c;
    benchmark::DoNotOptimize(skyforge::mcap::scan(path.string(), c));
    n += 10000;
  }
  fs::remove(path);
  state.SetItemsProcessed(n);
  state.SetBytesProcessed(n * state.range(0));
}
BENCHMARK(BM_mcap_scan)->Arg(300)->Arg(10000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
