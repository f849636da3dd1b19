// Loading, overlaying and validating the one Skyforge configuration (protobuf text format).
//
// Resolution order: built-in defaults (common/config/defaults.pbtxt, the paper's values) <- the
// arm's defaults (common/config/arms/<arm>.pbtxt; the arm is the last `arm:` the file or a
// snippet sets, SKYFORGE if none) <- the user's file <- each `--set` snippet, then the airframe
// preset named by sim.airframe.preset is applied under the user's airframe fields. A set field of the overlay replaces the base's; a set repeated field
// replaces the whole list (it does not append). The result is validated: every error names the
// field path, e.g. "sim.airframe.mass: must be > 0 (got -1)".
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "skyforge/config/config.pb.h"

namespace google::protobuf {
class Message;
}

namespace skyforge {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses text-format `text` into `out` (cleared first). `origin` names the source in errors.
// Throws ConfigError with line:column and the parser's reason.
void parse_text_config(std::string_view text, std::string_view origin, google::protobuf::Message& out);

// Copies every field that is set in `overlay` into `base`: singular messages recursively,
// repeated fields replace the base's list, scalars overwrite. Both must be the same type.
// (Protobuf's MergeFrom, after clearing in `base` each repeated field the overlay sets.)
void overlay_message(google::protobuf::Message& base, const google::protobuf::Message& overlay);

// The built-in default experiment (the Skyforge arm), preset applied.
config::Experiment default_experiment();
// The built-in defaults with one arm's overlay (no preset applied, not validated).
config::Experiment arm_defaults(config::Experiment::Arm arm);

// Airframe preset by name ("paper_100g", "crazyflie2"); throws ConfigError for unknown names.
config::Airframe airframe_preset(const std::string& name);
std::vector<std::string> airframe_preset_names();

// Full resolution: defaults <- file (if non-empty path) <- snippets; validated.
config::Experiment load_experiment(const std::string& path, const std::vector<std::string>& set_snippets = {});

// Same as load_experiment but from in-memory text (tests, fuzzing).
config::Experiment resolve_experiment(std::string_view text, std::string_view origin,
                                      const std::vector<std::string>& set_snippets = {});

// Validates a resolved experiment; returns all problems found (empty = valid).
std::vector<std::string> validate_experiment(const config::Experiment& e);

// The most whole control periods sim.plant.command_latency may delay a command.
inline constexpr int kMaxCommandLatency = 4;

// Observation size an env config gives (the layout: flight/flight_command.h).
int observation_dim(const config::Env& env);

// The model's own vehicle as a plant (every sim.plant range at one value): the attitude loop's
// response 1 / att_p and the motors of the airframe, no command latency, an observation latency
// of min(10 ms, sim.dt), every scale 1, no centre-of-mass offset or yaw torque, heading 0. The
// robustness sweep's nominal point; skyforge_print --plant nominal.
config::Plant nominal_plant(const config::Experiment& e);

// The experiment with env.residual_base cleared: what a controller that is not the residual's
// policy (the PIDs) flies, so that no base is added under its own command.
config::Experiment without_residual(const config::Experiment& e);

// Text-format dump (for run directories and --print-config).
std::string to_text(const google::protobuf::Message& m);

}  // namespace skyforge
