// skyforge_print: flies a whole part, layer by layer, along a slicer's toolpath (sim/print.h), with
// a PID or a trained printing policy (--checkpoint), and
// writes what was printed into -o DIR: print.json (the metrics), bead.csv, trace.csv, layers.csv
// and the figures (layer_<n>.svg top views, part_3d.svg); sim/tools/print_report.h says what
// each holds. The plant is drawn from the config's sim.plant with the seed; the disturbances are
// those of the config's print stage (print.stage), wind and noise each only when asked for.
// Bad input (a malformed G-code line, a missing file, a bad option or config) exits 2 with a
// message naming it.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "print_report.h"
#include "skyforge/actor/policy.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/common/process.h"
#include "skyforge/sim/print.h"

namespace {

namespace sim = skyforge::sim;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::string gcode, csv, out, config = "deploy/configs/print.pbtxt", controller = "pid_payload", plant = "family";
  std::string checkpoint;
  std::vector<std::string> sets;
  double scale = 1.0, speed = 0.0;
  bool wind = false, noise = false, no_figures = false;
  std::uint64_t seed = 7777;
  std::string log_level = "info";
};

void add_options(CLI::App& app, Options& o) {
  auto* g = app.add_option("--gcode", o.gcode, "G-code file as a slicer writes it");
  auto* c = app.add_option("--csv", o.csv, "CSV toolpath x,y,z,extrude[,speed][,e_per_m] in metres (sim/toolpath.h)");
  g->excludes(c);
  app.add_option("--scale", o.scale, "Slicer millimetres to metres: m = mm * scale / 1000, > 0 (G-code only)");
  app.add_option("--speed", o.speed, "Print speed, m/s: replaces the feed rate of every extruding move (0: keep)");
  auto* ctl = app.add_option("--controller", o.controller, "pid (nominal mass) or pid_payload (online mass estimate)")
                  ->check(CLI::IsMember({"pid", "pid_payload"}));
  app.add_option("--checkpoint", o.checkpoint,
                 "Fly this policy checkpoint (PolicySnapshot .pb of a printing run; use its config.pbtxt with -c)")
      ->excludes(ctl);
  app.add_flag("--wind", o.wind, "Fly in the print stage's wind and gusts (default: calm)");
  app.add_flag("--noise", o.noise, "Measure with the print stage's noise (default: none)");
  app.add_option("--seed", o.seed, "Seed of the plant, the wind and the noise");
  app.add_option("--plant", o.plant,
                 "family: a vehicle drawn from the config's sim.plant with the seed; nominal: the model's own "
                 "(the robustness sweep's nominal point), with any sim.plant field of --set on top (one factor "
                 "moved: --set 'sim { plant { command_latency { lo: 2 hi: 2 } } }')")
      ->check(CLI::IsMember({"family", "nominal"}));
  app.add_option("-c,--config", o.config, "Experiment config (protobuf text format)");
  app.add_option("--set", o.sets, "Config snippet laid over the file, e.g. 'print { material: 0.03 }' (repeatable)");
  app.add_option("-o,--out", o.out, "Output directory (created)")->required();
  app.add_flag("--no-figures", o.no_figures, "Skip the SVG figures");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off");
}

// The print stage with the disturbances asked for: wind (steady and gusts) only with --wind,
// measurement noise only with --noise; asking for one the stage does not have is an error.
void apply_conditions(skyforge::config::Experiment& cfg, const Options& o) {
  auto* st = cfg.mutable_curriculum()->mutable_stage(sim::print_stage(cfg));
  const bool has_wind = st->wind().steady_speed().hi() > 0 || st->wind().gust_std() > 0;
  const bool has_noise = st->noise_position() > 0 || st->noise_velocity() > 0 || st->noise_attitude() > 0 ||
                         st->noise_accel() > 0;
  if (o.wind && !has_wind) throw UsageError("--wind: the print stage '" + st->name() + "' has no wind (config " + o.config + ")");
  if (o.noise && !has_noise) throw UsageError("--noise: the print stage '" + st->name() + "' has no noise (config " + o.config + ")");
  if (!o.wind) st->clear_wind();
  if (!o.noise) {
    st->set_noise_position(0);
    st->set_noise_velocity(0);
    st->set_noise_attitude(0);
    st->set_noise_accel(0);
  }
}

int run(const Options& o, bool scale_given) {
  skyforge::init_logging(o.log_level);
  if (o.gcode.empty() == o.csv.empty()) throw UsageError("give one of --gcode FILE or --csv FILE");
  if (!o.csv.empty() && scale_given) throw UsageError("--scale applies to G-code only (a CSV path is in metres)");
  if (!(o.scale > 0) || !std::isfinite(o.scale)) throw UsageError("--scale must be a number > 0");
  if (!(o.speed >= 0) || !std::isfinite(o.speed)) throw UsageError("--speed must be >= 0");
  if (!std::filesystem::exists(o.config)) throw UsageError("config " + o.config + " not found (-c FILE)");
  skyforge::config::Experiment cfg = skyforge::load_experiment(o.config, o.sets);
  apply_conditions(cfg, o);
  if (o.plant == "nominal") {
    skyforge::config::Plant plant = skyforge::nominal_plant(cfg);
    for (const auto& s : o.sets) {  // laid over as load_experiment lays each --set
      skyforge::config::Experiment e;
      skyforge::parse_text_config(s, "--set", e);
      if (e.sim().has_plant()) skyforge::overlay_message(plant, e.sim().plant());
    }
    *cfg.mutable_sim()->mutable_plant() = plant;
  }
  if (o.checkpoint.empty()) cfg = skyforge::without_residual(cfg);  // a PID flies without a base
  sim::ToolpathOptions topt;
  topt.scale = o.scale;
  topt.print_speed = o.speed;
  sim::Toolpath path;
  const std::string source = o.gcode.empty() ? o.csv : o.gcode;
  try {
    path = o.gcode.empty() ? sim::read_toolpath_csv_file(o.csv, topt) : sim::read_gcode_file(o.gcode, topt);
  } catch (const sim::ToolpathError& e) {
    throw UsageError(e.what());
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) throw UsageError("cannot create " + o.out + ": " + ec.message());

  const sim::EnvModel model(cfg);
  std::unique_ptr<sim::PrintJob> job;
  try {
    job = std::make_unique<sim::PrintJob>(model, path);
  } catch (const sim::ReferenceError& e) {
    throw UsageError(source + ": " + e.what());
  }
  const auto& ref = job->reference();
  spdlog::info("{}: {} layers, {:.2f} m of extrusion, {:.2f} m in all, {:.1f} s to print ({} extruding moves' speed "
               "brought into [{}, {}] m/s); {} on the {} model ({} plant), stage {}{}{}, seed {}",
               source, path.layers.size(), ref.extrude_length(), ref.length(), ref.duration(), ref.clamped_segments(),
               cfg.print().min_print_speed(), cfg.print().max_print_speed(),
               o.checkpoint.empty() ? o.controller : "policy " + o.checkpoint, model.vehicle().name(), o.plant,
               model.stage(job->stage()).name(), o.wind ? ", wind" : "", o.noise ? ", noise" : "", o.seed);
  sim::PrintResult r;
  if (!o.checkpoint.empty()) {
    const auto snap = skyforge::actor::load_snapshot(o.checkpoint);
    skyforge::actor::check_snapshot_fits(snap, cfg, "checkpoint " + o.checkpoint);
    skyforge::actor::Policy policy = skyforge::actor::policy_from_snapshot(snap);
    r = job->fly(
        [&](std::span<const float> obs) {
          std::array<float, sim::kActionDim> a{};
          policy.act(obs, 1, a);
          return a;
        },
        o.seed);
  } else {
    sim::PidController pid(o.controller == "pid" ? cfg.pid() : cfg.pid_payload(), model);
    pid.reset();
    r = job->fly([&](std::span<const float> obs) { return pid.act(obs); }, o.seed);
  }

  sim::report::PrintInfo info;
  info.source = source;
  info.controller = o.checkpoint.empty() ? o.controller : "policy " + o.checkpoint;
  info.plant = o.plant;
  info.config = o.config;
  info.scale = o.gcode.empty() ? 1.0 : o.scale;
  info.speed = o.speed;
  info.wind = o.wind;
  info.noise = o.noise;
  info.seed = o.seed;
  info.material_kg = cfg.print().material();
  info.reference_duration_s = ref.duration();
  info.clamped_segments = ref.clamped_segments();
  const std::string dir = o.out;
  {
    std::ofstream j(dir + "/print.json");
    j << sim::report::print_json(r, info);
    j.close();
    if (!j) throw std::runtime_error("cannot write " + dir + "/print.json");
  }
  sim::report::write_bead_csv(r, job->path(), dir + "/bead.csv");
  sim::report::write_trace_csv(r, dir + "/trace.csv");
  sim::report::write_layers_csv(r, dir + "/layers.csv");
  if (!o.no_figures) sim::report::write_figures(r, job->path(), dir);
  const auto& d = r.deposition;
  std::printf("print: %s, layers %d/%d, deposition error mean %.1f mm p95 %.1f mm max %.1f mm, coverage %.1f %%, "
              "linear density error %.1f %%, material %.1f g (laid %.1f g, lost %.1f g), %.1f s, crashes %d\n",
              r.end == sim::PrintEnd::kCrash ? "crashed" : "done", r.layers_completed, r.layers, d.mean_error * 1000,
              d.p95_error * 1000, d.max_error * 1000, d.coverage * 100, d.linear_density_error * 100, r.fed_kg * 1000,
              r.laid_kg * 1000, r.lost_kg * 1000, r.print_time_s, r.end == sim::PrintEnd::kCrash ? 1 : 0);
  std::printf("written to %s (print.json, bead.csv, trace.csv, layers.csv%s)\n", dir.c_str(),
              o.no_figures ? "" : ", layer_<n>.svg, part_3d.svg");
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_print: fly a slicer's toolpath with the nozzle, layer by layer, and judge the bead"};
  app.option_defaults()->always_capture_default();
  Options o;
  add_options(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : skyforge::kExitBadInput;
  }
  const bool scale_given = app.count("--scale") > 0;
  return skyforge::run_main<UsageError>("skyforge_print", [&] { return run(o, scale_given); });
}
