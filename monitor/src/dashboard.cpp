#include "skyforge/monitor/dashboard.h"
#include "skyforge/monitor/listen_address.h"

// Before httplib.h: it includes <resolv.h>, whose `_res` macro breaks Eigen's headers (which
// monitor_node.h reaches through the DDS layer); clang-format would regroup them.
// clang-format off
#include "skyforge/monitor/monitor_node.h"
#include "skyforge/monitor/topic_fields.h"
#include <httplib.h>
// clang-format on
#include <netdb.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <string_view>

namespace skyforge::embedded {
// learner/CMakeLists.txt embeds these (cmake/EmbedText.cmake).
extern const char* const dashboard_index_html;
extern const char* const uplot_min_js;
extern const char* const uplot_min_css;
extern const char* const uplot_license;
}  // namespace skyforge::embedded

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;

void serve_text(httplib::Server& s, const char* path, const char* text, const char* type, bool no_store) {
  const std::string_view body(text);
  s.Get(path, [body, type, no_store](const httplib::Request&, httplib::Response& res) {
    if (no_store) res.set_header("Cache-Control", "no-store");
    res.set_content(body.data(), body.size(), type);
  });
}

}  // namespace

Dashboard::Dashboard(const std::string& host_port, int domain)
    : domain_(domain), where_(parse_host_port(host_port, "--http")), server_(std::make_unique<httplib::Server>()) {
  auto& s = *server_;
  // httplib's default sets SO_REUSEPORT, with which a second monitor would bind the same port and
  // share its connections with the first instead of failing: SO_REUSEADDR only (a restarted
  // monitor still gets its port back at once).
  s.set_socket_options([](socket_t fd) {
    int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // A few threads are plenty for a page and scripts; a browser's idle keep-alive connection holds
  // one, so they are let go after 2 s.
  s.new_task_queue = [] { return new httplib::ThreadPool(4); };
  s.set_keep_alive_timeout(2);
  serve_text(s, "/", embedded::dashboard_index_html, "text/html; charset=utf-8", true);
  serve_text(s, "/index.html", embedded::dashboard_index_html, "text/html; charset=utf-8", true);
  serve_text(s, "/vendor/uPlot.iife.min.js", embedded::uplot_min_js, "application/javascript", false);
  serve_text(s, "/vendor/uPlot.min.css", embedded::uplot_min_css, "text/css", false);
  serve_text(s, "/vendor/uPlot.LICENSE", embedded::uplot_license, "text/plain; charset=utf-8", false);
  s.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(state_json(), "application/json");
  });
  s.Get("/api/evaluations", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(evaluations_json(), "application/json");
  });
  s.Get("/api/history", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(history_json(), "application/json");
  });

  if (where_.port == 0) {
    const int port = s.bind_to_any_port(where_.host);
    if (port < 0) throw UsageError("--http " + host_port + ": cannot listen there: " + bind_problem(where_));
    where_.port = port;
  } else if (!s.bind_to_port(where_.host, where_.port)) {
    throw UsageError("--http " + host_port + ": cannot listen there: " + bind_problem(where_));
  }
  thread_ = std::thread([this] {
    server_->listen_after_bind();
    listen_returned_ = true;
  });
  // Until it serves: stop() before then would be missed and leave the thread listening.
  while (!server_->is_running() && !listen_returned_) std::this_thread::sleep_for(1ms);
  if (where_.host != "127.0.0.1" && where_.host != "localhost" && where_.host != "::1")
    spdlog::warn("dashboard on {}: reachable from other hosts, and it has no authentication", where_.host);
  spdlog::info("dashboard at {} (JSON: /api/state, /api/history)", url());
}

Dashboard::~Dashboard() {
  server_->stop();
  if (thread_.joinable()) thread_.join();
}

std::string Dashboard::url() const {
  const bool v6 = where_.host.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + where_.host + "]" : where_.host) + ":" + std::to_string(where_.port) + "/";
}

void Dashboard::on_actor(const msg::ActorStats& s, Clock::time_point t) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_.on_actor(s, t)) history_.on_actor(s, since_start(t));
}

void Dashboard::on_replay(const msg::ReplayStats& s, Clock::time_point t) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_.on_replay(s, t)) history_.on_replay(s, since_start(t));
}

void Dashboard::on_learner(const msg::LearnerStats& s, Clock::time_point t) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_.on_learner(s, t)) history_.on_learner(s, since_start(t));
}

void Dashboard::on_participant(const ParticipantEvent& e) {
  std::lock_guard<std::mutex> lock(mu_);
  state_.on_participant(e);
  history_.on_participant(e, since_start(e.when));
}

void Dashboard::on_evaluation(const msg::Evaluation& e, Clock::time_point t) {
  JsonObject summary;
  summary.field("t_s", since_start(t));
  fields(e, [&](const char* name, const auto& v) {
    if constexpr (std::is_arithmetic_v<std::decay_t<decltype(v)>> || std::is_same_v<std::decay_t<decltype(v)>, std::string>)
      summary.field(name, v);
  });
  // The flight as columns, for the 3-D view: t, x, y, z and the target's x, y, z (a print: the
  // nozzle tip and its reference, and bead: 0 nozzle off, 1 material lost, 2 laid; the print view).
  static constexpr const char* kColumns[7] = {"t", "x", "y", "z", "target_x", "target_y", "target_z"};
  std::vector<std::vector<float>> cols(7);
  for (std::size_t i = 0; i + 7 <= e.trajectory().size(); i += 7)
    for (std::size_t c = 0; c < 7; ++c) cols[c].push_back(e.trajectory()[i + c]);
  JsonObject flight(true);
  flight.field("env_steps", e.env_steps()).field("stage_name", e.stage_name());
  for (std::size_t c = 0; c < 7; ++c) flight.field(kColumns[c], cols[c]);
  flight.field("print", e.print());
  if (e.print()) flight.field("bead", e.bead());
  std::lock_guard<std::mutex> lock(mu_);
  evaluations_.push_back(summary.str());
  trajectory_ = flight.str();
}

std::string Dashboard::evaluations_json() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::string out = "{\"evaluations\":[";
  for (std::size_t i = 0; i < evaluations_.size(); ++i) out += (i ? "," : "") + evaluations_[i];
  out += "],\"trajectory\":" + (trajectory_.empty() ? std::string("null") : trajectory_) + "}";
  return out;
}

std::string Dashboard::state_json() const {
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(mu_);
  std::string out = monitor::state_json(state_, history_, now, since_start(now), domain_);
  // The newest evaluation, spliced into the object (state_json is one JSON object).
  if (!out.empty() && out.back() == '}')
    out.insert(out.size() - 1, ",\"evaluations\":" + std::to_string(evaluations_.size()) +
                                   ",\"evaluation\":" + (evaluations_.empty() ? std::string("null") : evaluations_.back()));
  return out;
}

std::string Dashboard::history_json() const {
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(mu_);
  return history_.json(since_start(now));
}

}  // namespace skyforge::monitor
