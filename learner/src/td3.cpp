#include "skyforge/learner/td3.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "skyforge/common/checkpoint.h"

namespace skyforge::learner {
namespace {

nn::MlpSpec spec(int in, const google::protobuf::RepeatedField<std::int32_t>& hidden, int out, nn::Output o) {
  nn::MlpSpec s;
  s.inputs = in;
  s.hidden.assign(hidden.begin(), hidden.end());
  s.outputs = out;
  s.output = o;
  return s;
}

nn::AdamConfig adam(double lr) {
  nn::AdamConfig c;
  c.lr = static_cast<float>(lr);
  return c;
}

}  // namespace

Td3::Td3(const config::Agent& cfg, int obs_dim, int action_dim, std::uint64_t seed)
    : cfg_(cfg),
      obs_dim_(obs_dim),
      action_dim_(action_dim),
      twin_(cfg.algorithm() == config::Agent::TD3),
      rng_(derive_seed(seed, 0)),
      actor_(spec(obs_dim, cfg.actor_hidden(), action_dim, nn::Output::kTanh)) {
  if (obs_dim <= 0 || action_dim <= 0) throw std::invalid_argument("Td3: dimensions must be positive");
  const auto scale = static_cast<float>(cfg.init_scale());
  Rng actor_rng(derive_seed(seed, 1));
  actor_.init(actor_rng, scale, cfg.init_bias(), static_cast<float>(cfg.actor_output_init_scale()));
  actor_target_ = actor_;
  actor_opt_ = nn::Adam(actor_.num_params(), adam(cfg.actor_lr()));
  const int n_critics = twin_ ? 2 : 1;
  for (int i = 0; i < n_critics; ++i) {
    nn::Mlp c(spec(obs_dim + action_dim, cfg.critic_hidden(), 1, nn::Output::kLinear));
    Rng critic_rng(derive_seed(seed, 2 + static_cast<std::uint64_t>(i)));
    c.init(critic_rng, scale, cfg.init_bias());
    critic_targets_.push_back(c);
    critic_opts_.emplace_back(c.num_params(), adam(cfg.critic_lr()));
    critics_.push_back(std::move(c));
  }
  pair_ = std::make_shared<TaskPair>(twin_ ? static_cast<int>(cfg.threads()) : 1);
  // One set of scratch per thread: on one thread the critics share it (it stays in cache).
  parallel_ = pair_->threads() == 2;
  work_.resize(parallel_ ? critics_.size() : 1);
  loss_.assign(critics_.size(), 0.0);
  grad_norm_.assign(critics_.size(), 0.0);
}

void Td3::build_critic_input(std::span<const float> obs, const nn::Matrix& actions, std::size_t n, nn::Matrix& out) const {
  const auto cols = static_cast<Eigen::Index>(n);
  out.resize(obs_dim_ + action_dim_, cols);
  out.topRows(obs_dim_) = nn::ConstMatrixMap(obs.data(), obs_dim_, cols);
  out.bottomRows(action_dim_) = actions;
}

template <class F>
void Td3::for_each_critic(F&& f) {
  if (parallel_) {
    pair_->run([&] { f(std::size_t{0}); }, [&] { f(std::size_t{1}); });
  } else {
    for (std::size_t i = 0; i < critics_.size(); ++i) f(i);
  }
}

void Td3::critic_step(std::size_t i, const replay::Batch& b, std::vector<double>* td_error) {
  const std::size_t n = b.size;
  const auto cols = static_cast<Eigen::Index>(n);
  const float inv_n = 1.0f / static_cast<float>(n);
  const bool weighted = b.weight.size() == n;
  nn::Mlp& critic = critics_[i];
  CriticWork& w = work_[parallel_ ? i : 0];
  critic.forward(q_in_, w.ws);
  if (i == 0) mean_q0_ = static_cast<double>(w.ws.output().mean());
  w.dq = w.ws.output() - y_;  // Q - y
  if (i == 0 && td_error) {
    td_error->resize(n);
    for (std::size_t k = 0; k < n; ++k) (*td_error)[k] = std::abs(static_cast<double>(w.dq(0, static_cast<Eigen::Index>(k))));
  }
  double loss = 0.0;
  for (Eigen::Index j = 0; j < cols; ++j) {
    const float wt = weighted ? b.weight[static_cast<std::size_t>(j)] : 1.0f;
    loss += 0.5 * static_cast<double>(wt) * static_cast<double>(w.dq(0, j)) * static_cast<double>(w.dq(0, j));
    w.dq(0, j) *= wt * inv_n;
  }
  loss_[i] = loss / static_cast<double>(n);
  w.grad.assign(critic.num_params(), 0.0f);
  critic.backward(w.ws, w.dq, w.grad, nullptr);
  grad_norm_[i] = nn::clip_grad_norm(w.grad, static_cast<float>(cfg_.grad_clip()));
  critic_opts_[i].step(critic.params(), w.grad);
}

void Td3::actor_step(const replay::Batch& b, UpdateStats& st) {
  const auto cols = static_cast<Eigen::Index>(b.size);
  const float inv_n = 1.0f / static_cast<float>(b.size);
  actor_.forward(nn::ConstMatrixMap(b.obs.data(), obs_dim_, cols), ws_actor_);
  build_critic_input(b.obs, ws_actor_.output(), b.size, q_actor_in_);
  // On one thread critic 0's scratch is free here (its step is done, critic 1's comes after).
  nn::Workspace& wc = parallel_ ? ws_actor_critic_ : work_[0].ws;
  critics_[0].forward(q_actor_in_, wc);
  st.actor_loss = -static_cast<double>(wc.output().mean());
  dq_actor_.setConstant(1, cols, -inv_n);  // d(-mean Q)/dQ
  grad_discard_.assign(critics_[0].num_params(), 0.0f);  // critic gradient is discarded
  critics_[0].backward(wc, dq_actor_, grad_discard_, &dx_);
  grad_actor_.assign(actor_.num_params(), 0.0f);
  dy_actor_ = dx_.bottomRows(action_dim_);
  add_smoothness(b, st);
  actor_.backward(ws_actor_, dy_actor_, grad_actor_, nullptr);
  st.actor_grad_norm = nn::clip_grad_norm(grad_actor_, static_cast<float>(cfg_.grad_clip()));
  actor_opt_.step(actor_.params(), grad_actor_);
}

// The CAPS terms: each adds lambda mean_b |mu(s) - mu(x)|^2 with x the next state (temporal) or
// a perturbed copy of s (spatial), backpropagated through both forward passes: into dy_actor_
// for mu(s), and directly into grad_actor_ for mu(x).
void Td3::add_smoothness(const replay::Batch& b, UpdateStats& st) {
  const auto cols = static_cast<Eigen::Index>(b.size);
  const double inv_n = 1.0 / static_cast<double>(b.size);
  auto term = [&](double lambda, const Eigen::Ref<const nn::Matrix>& x, nn::Workspace& ws) {
    actor_.forward(x, ws);
    caps_diff_ = ws_actor_.output() - ws.output();
    st.smoothness_loss += lambda * inv_n * static_cast<double>(caps_diff_.squaredNorm());
    caps_diff_ *= static_cast<float>(2.0 * lambda * inv_n);
    dy_actor_ += caps_diff_;
    caps_diff_ = -caps_diff_;
    actor_.backward(ws, caps_diff_, grad_actor_, nullptr);
  };
  if (cfg_.caps_temporal() > 0)
    term(cfg_.caps_temporal(), nn::ConstMatrixMap(b.next_obs.data(), obs_dim_, cols), ws_caps_next_);
  if (cfg_.caps_spatial() > 0) {
    caps_near_in_ = nn::ConstMatrixMap(b.obs.data(), obs_dim_, cols);
    for (Eigen::Index k = 0; k < caps_near_in_.size(); ++k)
      caps_near_in_.data()[k] += static_cast<float>(cfg_.caps_spatial_std() * rng_.normal());
    term(cfg_.caps_spatial(), caps_near_in_, ws_caps_near_);
  }
}

UpdateStats Td3::update(const replay::Batch& b, std::vector<double>* td_error) {
  if (b.obs_dim != obs_dim_ || b.action_dim != action_dim_ || b.size == 0)
    throw std::invalid_argument("Td3::update: batch dimensions do not match the agent");
  const std::size_t n = b.size;
  const auto cols = static_cast<Eigen::Index>(n);
  UpdateStats st;

  // Target actions (on the calling thread: the smoothing noise is drawn in a fixed order).
  actor_target_.forward(nn::ConstMatrixMap(b.next_obs.data(), obs_dim_, cols), ws_actor_target_);
  next_act_ = ws_actor_target_.output();
  if (twin_ && cfg_.target_noise_std() > 0) {
    const double clip = cfg_.target_noise_clip();
    for (Eigen::Index k = 0; k < next_act_.size(); ++k) {
      const double e = std::clamp(cfg_.target_noise_std() * rng_.normal(), -clip, clip);
      next_act_.data()[k] = static_cast<float>(std::clamp(static_cast<double>(next_act_.data()[k]) + e, -1.0, 1.0));
    }
  }
  // Targets: y = r + gamma (1 - done) min_i Q_i,targ(s', a').
  build_critic_input(b.next_obs, next_act_, n, q_next_in_);
  if (parallel_) {
    for_each_critic([&](std::size_t i) { critic_targets_[i].forward(q_next_in_, work_[i].ws_target); });
    y_ = work_[0].ws_target.output().cwiseMin(work_[1].ws_target.output());
  } else {
    critic_targets_[0].forward(q_next_in_, work_[0].ws_target);
    y_ = work_[0].ws_target.output();
    for (std::size_t i = 1; i < critics_.size(); ++i) {
      critic_targets_[i].forward(q_next_in_, work_[0].ws_target);
      y_ = y_.cwiseMin(work_[0].ws_target.output());
    }
  }
  const auto gamma = static_cast<float>(std::pow(cfg_.gamma(), static_cast<double>(cfg_.n_step())));
  for (Eigen::Index j = 0; j < cols; ++j) {
    const auto k = static_cast<std::size_t>(j);
    y_(0, j) = b.reward[k] + gamma * (1.0f - b.done[k]) * y_(0, j);
  }
  st.mean_target = static_cast<double>(y_.mean());

  // Critic regressions side by side; the delayed actor step follows critic 0's on its thread
  // (it reads critic 0 only, after its step, as a sequential update would).
  act_ = nn::ConstMatrixMap(b.action.data(), action_dim_, cols);
  build_critic_input(b.obs, act_, n, q_in_);
  const bool update_actor = updates_ % static_cast<std::int64_t>(cfg_.policy_delay()) == 0;
  for_each_critic([&](std::size_t i) {
    critic_step(i, b, td_error);
    if (i == 0 && update_actor) actor_step(b, st);
  });
  st.mean_q = mean_q0_;
  for (double l : loss_) st.critic_loss += l / static_cast<double>(critics_.size());
  st.critic_grad_norm = grad_norm_[0];
  ++updates_;

  if (update_actor) {
    st.actor_updated = true;
    ++actor_updates_;
    if ((actor_updates_ - 1) % static_cast<std::int64_t>(cfg_.target_update_interval()) == 0) {
      const auto tau = static_cast<float>(cfg_.tau());
      nn::soft_update(actor_target_.params(), actor_.params(), tau);
      for (std::size_t i = 0; i < critics_.size(); ++i)
        nn::soft_update(critic_targets_[i].params(), critics_[i].params(), tau);
    }
  }
  return st;
}

config::AgentState Td3::save_state() const {
  config::AgentState s;
  s.set_algorithm(twin_ ? "TD3" : "DDPG");
  s.set_obs_dim(obs_dim_);
  s.set_action_dim(action_dim_);
  s.mutable_actor()->Add(actor_.params().begin(), actor_.params().end());
  s.mutable_actor_target()->Add(actor_target_.params().begin(), actor_target_.params().end());
  *s.mutable_actor_opt() = save_adam(actor_opt_);
  for (std::size_t i = 0; i < critics_.size(); ++i) {
    auto* c = s.add_critics();
    c->mutable_params()->Add(critics_[i].params().begin(), critics_[i].params().end());
    c->mutable_target()->Add(critic_targets_[i].params().begin(), critic_targets_[i].params().end());
    *c->mutable_opt() = save_adam(critic_opts_[i]);
  }
  *s.mutable_rng() = save_rng(rng_);
  s.set_updates(updates_);
  s.set_actor_updates(actor_updates_);
  return s;
}

void Td3::restore_state(const config::AgentState& s) {
  const std::string algo = twin_ ? "TD3" : "DDPG";
  if (s.algorithm() != algo)
    throw CheckpointError("agent checkpoint is " + s.algorithm() + ", this run trains " + algo);
  if (s.obs_dim() != obs_dim_ || s.action_dim() != action_dim_)
    throw CheckpointError("agent checkpoint has " + std::to_string(s.obs_dim()) + " observations and " +
                          std::to_string(s.action_dim()) + " actions, this run has " + std::to_string(obs_dim_) +
                          " and " + std::to_string(action_dim_));
  if (s.critics_size() != num_critics())
    throw CheckpointError("agent checkpoint has " + std::to_string(s.critics_size()) + " critics, expected " +
                          std::to_string(num_critics()));
  if (s.updates() < 0 || s.actor_updates() < 0 || s.actor_updates() > s.updates())
    throw CheckpointError("agent checkpoint has inconsistent update counters");
  // Restore into copies and swap in only when everything fitted.
  Td3 next = *this;
  load_floats(s.actor(), next.actor_.params(), "agent.actor");
  load_floats(s.actor_target(), next.actor_target_.params(), "agent.actor_target");
  load_adam(s.actor_opt(), next.actor_opt_, "agent.actor_opt");
  for (int i = 0; i < s.critics_size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const std::string what = "agent.critics[" + std::to_string(i) + "]";
    load_floats(s.critics(i).params(), next.critics_[k].params(), what + ".params");
    load_floats(s.critics(i).target(), next.critic_targets_[k].params(), what + ".target");
    load_adam(s.critics(i).opt(), next.critic_opts_[k], what + ".opt");
  }
  for (auto* net : {&next.actor_, &next.actor_target_})
    for (float p : net->params())
      if (!std::isfinite(p)) throw CheckpointError("agent checkpoint holds non-finite actor parameters");
  next.rng_ = load_rng(s.rng(), "agent.rng");
  next.updates_ = s.updates();
  next.actor_updates_ = s.actor_updates();
  *this = std::move(next);
}

void normalize_batch(replay::Batch& b, std::span<const double> mean, std::span<const double> std) {
  const auto d = static_cast<std::size_t>(b.obs_dim);
  if (mean.size() != d || std.size() != d) throw std::invalid_argument("normalize_batch: normaliser size mismatch");
  for (std::size_t k = 0; k < b.size; ++k) {
    for (std::size_t i = 0; i < d; ++i) {
      b.obs[k * d + i] = static_cast<float>((b.obs[k * d + i] - mean[i]) / std[i]);
      b.next_obs[k * d + i] = static_cast<float>((b.next_obs[k * d + i] - mean[i]) / std[i]);
    }
  }
}

}  // namespace skyforge::learner
