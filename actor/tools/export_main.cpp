// skyforge_export: turns a trained policy checkpoint (PolicySnapshot .pb) into one
// dependency-free C header for a flight controller (see skyforge/actor/export.h), or into an
// ONNX model for inference runtimes (see skyforge/actor/export_onnx.h).
//   skyforge_export --checkpoint runs/x/checkpoints/policy_final.pb --out policy.h [--prefix
//   skyforge_policy]
//   skyforge_export --checkpoint runs/x/checkpoints/policy_final.pb --format onnx --out policy.onnx
// Exit status: 0 written, 2 bad input (missing/corrupt/invalid checkpoint, bad prefix, bad or
// missing options), 1 other errors (e.g. the output cannot be written).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "skyforge/common/process.h"
#include "skyforge/actor/export.h"
#include "skyforge/actor/export_onnx.h"
#include "skyforge/actor/snapshot.h"

namespace {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "skyforge_export: export a policy checkpoint as a C header for flight controllers or as an "
      "ONNX model"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  std::string checkpoint, out_path, format = "c", prefix = "skyforge_policy";
  app.add_option("--checkpoint", checkpoint, "Policy checkpoint (PolicySnapshot, binary .pb)")
      ->required();
  app.add_option("--out", out_path, "File to write (replaced atomically)")->required();
  app.add_option("--format", format,
                 "c: dependency-free C header (default); onnx: ONNX model (opset " +
                     std::to_string(skyforge::actor::kOnnxOpset) + ", input '" +
                     skyforge::actor::kOnnxInput + "', output '" + skyforge::actor::kOnnxOutput +
                     "')")
      ->check(CLI::IsMember({"c", "onnx"}));
  auto* prefix_opt = app.add_option(
      "--prefix", prefix, "Prefix of every name in the header (a C identifier; --format c)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help (rc 0) or the usage error
    return rc == 0 ? 0 : 2;
  }

  return skyforge::run_main<UsageError>("skyforge_export", [&] {
    const bool onnx = format == "onnx";
    // An ONNX model has no C names: a prefix given with it is a mistake worth reporting.
    if (onnx && prefix_opt->count() > 0)
      throw UsageError("--prefix applies to --format c only (an ONNX model has no C names)");
    if (!skyforge::actor::is_valid_export_prefix(prefix))
      throw UsageError("--prefix '" + prefix +
                       "' is not a valid C identifier prefix (letter first, then letters, digits "
                       "or '_'; no \"__\"; "
                       "at most 48 characters)");
    if (!std::filesystem::is_regular_file(checkpoint))
      throw UsageError("checkpoint '" + checkpoint + "' not found");
    skyforge::config::PolicySnapshot s;
    try {
      s = skyforge::actor::load_snapshot(checkpoint);  // parses and validates
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
    const std::string bytes =
        onnx ? skyforge::actor::export_onnx(s) : skyforge::actor::export_c_header(s, prefix);
    skyforge::actor::write_file_atomic(out_path, bytes);
    std::string arch;
    for (int i = 0; i < s.layer_sizes_size(); ++i)
      arch += (i ? "-" : "") + std::to_string(s.layer_sizes(i));
    const std::string what =
        onnx ? "ONNX opset " + std::to_string(skyforge::actor::kOnnxOpset) + ", input '" +
                   skyforge::actor::kOnnxInput + "' [batch, " + std::to_string(s.layer_sizes(0)) +
                   "], output '" + skyforge::actor::kOnnxOutput + "' [batch, " +
                   std::to_string(s.layer_sizes(s.layer_sizes_size() - 1)) + "]"
             : "prefix " + prefix;
    std::printf("wrote %s: %s policy %s (output %s), %d parameters, %s, %zu bytes\n",
                out_path.c_str(),
                s.algorithm().empty() ? "(unknown algorithm)" : s.algorithm().c_str(), arch.c_str(),
                s.output().c_str(), s.params_size(), what.c_str(), bytes.size());
    return skyforge::kExitOk;
  });
}
