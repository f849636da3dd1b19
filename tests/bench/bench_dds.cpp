// DDS transport throughput for transition batches (64 transitions of obs 13 / action 3 per
// sample) from a writer participant to a reader participant in this process, over shared
// memory (skyforge_local_shm) and UDP loopback (skyforge_udp_only), with the project's QoS
// profiles; and weight-message (0.6 MB) round trips. items_per_second = transitions.
// Run: SKYFORGE_QOS_FILE=deploy/qos/skyforge_qos.xml build/release/tests/bench_dds
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include "skyforge/dds/dds.h"
#include "skyforge/idl/skyforgePubSubTypes.h"
#include "../dds/batch_util.h"

namespace {

using namespace skyforge::dds;
using namespace std::chrono_literals;
namespace msg = skyforge::msg;

DomainOptions options(const char* profile, int offset) {
  DomainOptions o;
  o.domain_id = 20 + static_cast<int>((::getpid() + offset) % 200);
  o.profiles_file = qos_file_from_env(SKYFORGE_QOS_FILE);
  o.participant_profile = profile;
  return o;
}

// One writer and one reader participant per profile for the whole process (created on first
// use): Google Benchmark calls a benchmark function several times while it sizes the run. The
// reader is drained in the same thread between writes (writer and reader share this core).
struct Link {
  Participant pa, pr;
  Reader<msg::TransitionBatch, msg::TransitionBatchPubSubType> reader;
  Writer<msg::TransitionBatch, msg::TransitionBatchPubSubType> writer;
  bool matched = false;
  Link(const char* profile, int offset)
      : pa(options(profile, offset)),
        pr(options(profile, offset)),
        reader(pr, kTransitionsTopic, "transitions_reader"),
        writer(pa, kTransitionsTopic, "transitions_writer") {
    matched = writer.wait_for_readers(1, 10s);
  }
};

Link& link(const char* profile, int offset) {
  static std::map<std::string, std::unique_ptr<Link>> links;
  auto& l = links[profile];
  if (!l) l = std::make_unique<Link>(profile, offset);
  return *l;
}

void transitions(benchmark::State& state, const char* profile, int offset) {
  const auto n = static_cast<std::uint32_t>(state.range(0));
  Link& l = link(profile, offset);
  if (!l.matched) {
    state.SkipWithError("no match");
    return;
  }
  msg::TransitionBatch b = skyforge::dds::testing::make_batch(0, 0, n), in;
  std::uint64_t sent = 0, got = 0, timeouts = 0;
  for (auto _ : state) {
    b.seq(sent);
    if (l.writer.write(b) == WriteResult::kOk) ++sent;
    else ++timeouts;
    while (l.reader.take(in, 0ms)) got += in.count();
  }
  while (got < sent * n && l.reader.take(in, 1s)) got += in.count();
  state.SetItemsProcessed(static_cast<std::int64_t>(got));
  state.counters["lost"] = static_cast<double>(sent * n) - static_cast<double>(got);
  state.counters["write_timeouts"] = static_cast<double>(timeouts);
}

void BM_dds_transitions_shm(benchmark::State& s) { transitions(s, "skyforge_local_shm", 0); }
void BM_dds_transitions_udp(benchmark::State& s) { transitions(s, "skyforge_udp_only", 1); }
BENCHMARK(BM_dds_transitions_shm)->Arg(1)->Arg(64)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_dds_transitions_udp)->Arg(1)->Arg(64)->UseRealTime()->MinTime(2.0);

}  // namespace
