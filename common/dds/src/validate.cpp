#include "skyforge/dds/validate.h"

#include <cmath>

#include "skyforge/nn/policy_check.h"

namespace skyforge::dds {
namespace {

std::string str(std::uint64_t v) { return std::to_string(v); }

template <class V>
std::optional<std::string> check_values(const V& v, float max_abs, const char* what) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto x = v[i];
    if (!std::isfinite(x)) return std::string(what) + "[" + str(i) + "] is not finite";
    if (std::abs(x) > max_abs) return std::string(what) + "[" + str(i) + "] magnitude " + std::to_string(x) + " is absurd";
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> validate(const msg::TransitionBatch& b, const TransitionLimits& lim) {
  if (b.schema_version() != msg::TYPES_VERSION)
    return "schema_version " + str(b.schema_version()) + ", expected " + str(msg::TYPES_VERSION);
  if (b.count() == 0) return std::string("empty batch");
  if (b.count() > lim.max_count) return "count " + str(b.count()) + " exceeds " + str(lim.max_count);
  if (b.obs_dim() != lim.obs_dim || b.action_dim() != lim.action_dim)
    return "dimensions obs " + str(b.obs_dim()) + " action " + str(b.action_dim()) + ", expected " + str(lim.obs_dim) +
           " and " + str(lim.action_dim);
  const std::uint64_t n = b.count();
  if (b.obs().size() != n * lim.obs_dim || b.next_obs().size() != n * lim.obs_dim ||
      b.action().size() != n * lim.action_dim || b.reward().size() != n || b.done().size() != n)
    return std::string("array sizes do not match count and dimensions");
  if (auto e = check_values(b.obs(), lim.max_abs_obs, "obs")) return e;
  if (auto e = check_values(b.next_obs(), lim.max_abs_obs, "next_obs")) return e;
  if (auto e = check_values(b.action(), 1.0f, "action")) return e;
  if (auto e = check_values(b.reward(), lim.max_abs_reward, "reward")) return e;
  for (std::size_t i = 0; i < b.done().size(); ++i)
    if (b.done()[i] > 1) return "done[" + str(i) + "] is not 0 or 1";
  // Each transition ends at most one episode: more claimed episodes would only inflate the
  // update schedule (PER_EPISODE pays updates per ended episode).
  if (b.episodes() > b.count()) return "episodes " + str(b.episodes()) + " exceed count " + str(b.count());
  return std::nullopt;
}

std::optional<std::string> validate(const msg::PolicyWeights& w, std::uint32_t expected_inputs,
                                    std::uint32_t expected_outputs) {
  if (w.schema_version() != msg::TYPES_VERSION)
    return "schema_version " + str(w.schema_version()) + ", expected " + str(msg::TYPES_VERSION);
  // Versions count actor updates: 2^40 of them would take decades.
  if (w.version() > (1ull << 40)) return "version " + str(w.version()) + " is implausible (beyond 2^40 updates)";
  if (w.output_activation() > 1) return std::string("unknown output activation");
  return nn::check_policy(w.layer_sizes(), w.params(), w.norm_mean(), w.norm_std(),
                          {static_cast<int>(expected_inputs), static_cast<int>(expected_outputs)});
}

namespace {

std::optional<std::string> check_version(std::uint32_t v) {
  if (v != msg::TYPES_VERSION) return "schema_version " + str(v) + ", expected " + str(msg::TYPES_VERSION);
  return std::nullopt;
}

}  // namespace

std::optional<std::string> validate(const msg::SampleRequest& r, std::uint32_t max_transitions) {
  if (auto e = check_version(r.schema_version())) return e;
  if (r.batch_size() == 0 || r.num_batches() == 0) return std::string("empty request");
  if (static_cast<std::uint64_t>(r.batch_size()) * r.num_batches() > max_transitions)
    return "request of " + str(r.num_batches()) + " x " + str(r.batch_size()) + " exceeds " + str(max_transitions) +
           " transitions";
  return std::nullopt;
}

std::optional<std::string> validate(const msg::SampleBatch& b, std::uint32_t obs_dim, std::uint32_t action_dim) {
  if (auto e = check_version(b.schema_version())) return e;
  if (b.obs_dim() != obs_dim || b.action_dim() != action_dim)
    return "dimensions obs " + str(b.obs_dim()) + " action " + str(b.action_dim()) + ", expected " + str(obs_dim) +
           " and " + str(action_dim);
  const std::uint64_t n = static_cast<std::uint64_t>(b.num_batches()) * b.batch_size();
  if (n == 0) return std::string("empty sample batch");
  if (b.obs().size() != n * obs_dim || b.next_obs().size() != n * obs_dim || b.action().size() != n * action_dim ||
      b.reward().size() != n || b.done().size() != n || b.weight().size() != n || b.index().size() != n ||
      b.generation().size() != n)
    return std::string("array sizes do not match num_batches x batch_size and dimensions");
  if (b.norm_mean().size() != obs_dim || b.norm_std().size() != obs_dim)
    return std::string("normaliser size does not match obs_dim");
  for (std::size_t i = 0; i < obs_dim; ++i)
    if (!std::isfinite(b.norm_mean()[i]) || std::abs(b.norm_mean()[i]) > 1e6 || !(b.norm_std()[i] >= 1e-6) ||
        !(b.norm_std()[i] <= 1e6))
      return "normaliser entry " + str(i) + " invalid (mean beyond 1e6, or std outside [1e-6, 1e6])";
  if (auto e = check_values(b.obs(), 1e4f, "obs")) return e;
  if (auto e = check_values(b.next_obs(), 1e4f, "next_obs")) return e;
  if (auto e = check_values(b.action(), 1.0f, "action")) return e;
  if (auto e = check_values(b.reward(), 1e5f, "reward")) return e;
  if (auto e = check_values(b.weight(), 1e6f, "weight")) return e;
  for (std::size_t i = 0; i < b.done().size(); ++i)
    if (b.done()[i] != 0.0f && b.done()[i] != 1.0f) return "done[" + str(i) + "] is not 0 or 1";
  return std::nullopt;
}

std::optional<std::string> validate(const msg::PriorityUpdate& u, std::uint64_t capacity) {
  if (auto e = check_version(u.schema_version())) return e;
  if (u.index().size() != u.priority().size() || u.generation().size() != u.index().size())
    return std::string("index, generation and priority sizes differ");
  if (u.index().empty()) return std::string("empty priority update");
  for (std::size_t i = 0; i < u.index().size(); ++i) {
    if (u.index()[i] >= capacity) return "index " + str(u.index()[i]) + " beyond capacity " + str(capacity);
    if (!std::isfinite(u.priority()[i]) || u.priority()[i] < 0 || u.priority()[i] > 1e12)
      return "priority[" + str(i) + "] invalid";
  }
  return std::nullopt;
}

std::optional<std::string> validate(const msg::EpisodeBatch& e, std::uint32_t num_stages) {
  if (auto v = check_version(e.schema_version())) return v;
  const std::size_t n = e.count();
  if (n == 0 || n > 65536) return "count " + str(n) + " out of range";
  if (e.stage().size() != n || e.end().size() != n || e.episode_return().size() != n || e.steps().size() != n ||
      e.waypoints_reached().size() != n || e.final_distance().size() != n)
    return std::string("array sizes do not match count");
  for (std::size_t i = 0; i < n; ++i) {
    if (e.stage()[i] >= num_stages) return "stage[" + str(i) + "] " + str(e.stage()[i]) + " out of range";
    if (e.end()[i] < 1 || e.end()[i] > 4) return "end[" + str(i) + "] unknown";
  }
  if (auto v = check_values(e.episode_return(), 1e9f, "episode_return")) return v;
  if (auto v = check_values(e.final_distance(), 1e6f, "final_distance")) return v;
  return std::nullopt;
}

std::optional<std::string> validate(const msg::ReplayFlow& f) {
  if (auto e = check_version(f.schema_version())) return e;
  const std::size_t n = f.actor_id().size();
  if (f.last_seq().size() != n || f.actor_instance().size() != n || f.durable_next().size() != n)
    return std::string("actor_id, last_seq, actor_instance and durable_next sizes differ");
  return std::nullopt;
}

std::optional<std::string> validate(const msg::CurriculumStage& s, std::uint32_t num_stages) {
  if (auto e = check_version(s.schema_version())) return e;
  if (s.stage() >= num_stages) return "stage " + str(s.stage()) + " out of range (" + str(num_stages) + " stages)";
  return std::nullopt;
}

std::optional<std::string> validate(const msg::Evaluation& e) {
  if (auto err = check_version(e.schema_version())) return err;
  if (!(e.success_rate() >= 0 && e.success_rate() <= 1) || !(e.saturated_fraction() >= 0 && e.saturated_fraction() <= 1))
    return std::string("success_rate or saturated_fraction outside [0, 1]");
  for (double v : {e.mean_error(), e.precision(), e.crossing_error(), e.peak_tilt_deg(), e.peak_speed_mps(),
                   e.mean_waypoint_time_s(), e.wall_s()})
    if (!std::isfinite(v) || v < 0) return std::string("an error, peak or time that is negative or not finite");
  if (!std::isfinite(e.mean_return())) return std::string("mean_return not finite");
  if (e.trajectory_points() > kMaxEvaluationPoints)
    return "trajectory of " + str(e.trajectory_points()) + " points (at most " + str(kMaxEvaluationPoints) + ")";
  if (e.trajectory().size() != std::size_t{e.trajectory_points()} * 7)
    return "trajectory of " + str(e.trajectory().size()) + " floats for " + str(e.trajectory_points()) + " points";
  for (float v : e.trajectory())
    if (!std::isfinite(v)) return std::string("trajectory value not finite");
  if (e.bead().size() != (e.print() ? std::size_t{e.trajectory_points()} : 0))
    return "bead of " + str(e.bead().size()) + " entries for " + (e.print() ? "a print of " : "a flight (not a print) of ") +
           str(e.trajectory_points()) + " points";
  for (std::uint8_t v : e.bead())
    if (v > 2) return "bead entry " + str(v) + " (0 nozzle off, 1 material lost, 2 laid)";
  return std::nullopt;
}

}  // namespace skyforge::dds
