#include "skyforge/replay/nstep.h"

#include <stdexcept>
#include <string>

#include "skyforge/common/checkpoint.h"

namespace skyforge::replay {

void TransitionRows::clear() {
  count = 0;
  obs.clear();
  action.clear();
  reward.clear();
  next_obs.clear();
  done.clear();
}

NStep::NStep(std::size_t envs, int obs_dim, int action_dim, int n, double gamma)
    : envs_(envs), obs_dim_(obs_dim), action_dim_(action_dim), n_(n), gamma_(gamma), pending_(envs) {
  if (n < 1) throw std::invalid_argument("NStep: n must be >= 1, got " + std::to_string(n));
  if (obs_dim <= 0 || action_dim <= 0) throw std::invalid_argument("NStep: dimensions must be positive");
}

void NStep::emit(std::size_t env, std::size_t first, std::span<const float> next_obs, bool done,
                 TransitionRows& out) const {
  const auto& q = pending_[env];
  double ret = 0.0, g = 1.0;
  for (std::size_t k = first; k < q.size(); ++k, g *= gamma_) ret += g * static_cast<double>(q[k].reward);
  out.obs.insert(out.obs.end(), q[first].obs.begin(), q[first].obs.end());
  out.action.insert(out.action.end(), q[first].action.begin(), q[first].action.end());
  out.reward.push_back(static_cast<float>(ret));
  out.next_obs.insert(out.next_obs.end(), next_obs.begin(), next_obs.end());
  out.done.push_back(done ? 1.0f : 0.0f);
  ++out.count;
}

void NStep::add(std::span<const float> obs, std::span<const float> action, std::span<const float> reward,
                std::span<const float> next_obs, std::span<const std::uint8_t> terminated,
                std::span<const std::uint8_t> ended, TransitionRows& out) {
  const auto od = static_cast<std::size_t>(obs_dim_), ad = static_cast<std::size_t>(action_dim_);
  if (obs.size() != envs_ * od || next_obs.size() != envs_ * od || action.size() != envs_ * ad ||
      reward.size() != envs_ || terminated.size() != envs_ || ended.size() != envs_)
    throw std::invalid_argument("NStep::add: sizes do not match " + std::to_string(envs_) + " environments");
  const auto n = static_cast<std::size_t>(n_);
  for (std::size_t i = 0; i < envs_; ++i) {
    auto& q = pending_[i];
    q.push_back({{obs.begin() + static_cast<std::ptrdiff_t>(i * od), obs.begin() + static_cast<std::ptrdiff_t>((i + 1) * od)},
                 {action.begin() + static_cast<std::ptrdiff_t>(i * ad),
                  action.begin() + static_cast<std::ptrdiff_t>((i + 1) * ad)},
                 reward[i]});
    const auto next = next_obs.subspan(i * od, od);
    if (terminated[i]) {
      for (std::size_t first = 0; first < q.size(); ++first) emit(i, first, next, true, out);
      q.clear();
    } else if (ended[i]) {
      if (q.size() == n) emit(i, 0, next, false, out);
      q.clear();
    } else if (q.size() == n) {
      emit(i, 0, next, false, out);
      q.pop_front();
    }
  }
}

config::NStepState NStep::save_state() const {
  config::NStepState s;
  s.set_n(n_);
  for (const auto& q : pending_) {
    auto* e = s.add_envs();
    for (const Step& st : q) {
      e->mutable_obs()->Add(st.obs.begin(), st.obs.end());
      e->mutable_action()->Add(st.action.begin(), st.action.end());
      e->add_reward(st.reward);
    }
  }
  return s;
}

void NStep::restore_state(const config::NStepState& s) {
  if (s.n() != n_ || static_cast<std::size_t>(s.envs_size()) != envs_)
    throw CheckpointError("n-step state for n = " + std::to_string(s.n()) + " and " + std::to_string(s.envs_size()) +
                          " environments, this run has n = " + std::to_string(n_) + " and " + std::to_string(envs_));
  std::vector<std::deque<Step>> pending(envs_);
  const auto od = static_cast<std::size_t>(obs_dim_), ad = static_cast<std::size_t>(action_dim_);
  for (std::size_t i = 0; i < envs_; ++i) {
    const auto& e = s.envs(static_cast<int>(i));
    const auto k = static_cast<std::size_t>(e.reward_size());
    if (k >= static_cast<std::size_t>(n_) || static_cast<std::size_t>(e.obs_size()) != k * od ||
        static_cast<std::size_t>(e.action_size()) != k * ad)
      throw CheckpointError("n-step state of environment " + std::to_string(i) + " has inconsistent sizes");
    for (std::size_t j = 0; j < k; ++j)
      pending[i].push_back({{e.obs().begin() + static_cast<int>(j * od), e.obs().begin() + static_cast<int>((j + 1) * od)},
                            {e.action().begin() + static_cast<int>(j * ad), e.action().begin() + static_cast<int>((j + 1) * ad)},
                            e.reward(static_cast<int>(j))});
  }
  pending_ = std::move(pending);
}

}  // namespace skyforge::replay
