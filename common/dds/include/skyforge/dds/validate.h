// Validation of received messages: every sample from the wire is checked before anything is
// stored or applied; a bad one is rejected with the reason (to count and log), never stored.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "skyforge/idl/skyforge.h"

namespace skyforge::dds {

struct TransitionLimits {
  std::uint32_t obs_dim = 13;
  std::uint32_t action_dim = 3;
  std::uint32_t max_count = 65536;   // transitions per batch
  float max_abs_obs = 1e4f;          // |value| above this is absurd for this simulator
  float max_abs_reward = 1e5f;
};

// nullopt if the batch is valid, else why not.
std::optional<std::string> validate(const msg::TransitionBatch& b, const TransitionLimits& lim);

// Checks a weights message against the expected architecture (layer sizes) and finiteness.
std::optional<std::string> validate(const msg::PolicyWeights& w, std::uint32_t expected_inputs,
                                    std::uint32_t expected_outputs);

// The replay <-> learner and actor <-> replay control messages.
std::optional<std::string> validate(const msg::SampleRequest& r, std::uint32_t max_transitions);
std::optional<std::string> validate(const msg::SampleBatch& b, std::uint32_t obs_dim, std::uint32_t action_dim);
std::optional<std::string> validate(const msg::PriorityUpdate& u, std::uint64_t capacity);
std::optional<std::string> validate(const msg::EpisodeBatch& e, std::uint32_t num_stages);
std::optional<std::string> validate(const msg::ReplayFlow& f);
std::optional<std::string> validate(const msg::CurriculumStage& s, std::uint32_t num_stages);
// An in-run evaluation: rates in [0, 1], finite errors >= 0, a trajectory of
// trajectory_points x 7 finite floats (at most kMaxEvaluationPoints); a print's bead, one entry
// of 0-2 per point (none otherwise).
inline constexpr std::uint32_t kMaxEvaluationPoints = 2000;
std::optional<std::string> validate(const msg::Evaluation& e);

}  // namespace skyforge::dds
