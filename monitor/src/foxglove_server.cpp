#include "skyforge/monitor/foxglove_server.h"

#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "skyforge/monitor/listen_address.h"
#include "skyforge/monitor/monitor_node.h"
#include "skyforge/common/json_text.h"

namespace skyforge::monitor {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

constexpr const char* kSubprotocols[] = {"foxglove.websocket.v1", "foxglove.sdk.v1"};
constexpr std::size_t kMaxQueuedBytes = 32u << 20;
enum StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

void put_le(std::string& s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s += static_cast<char>((v >> (8 * i)) & 0xff);
}

// The first subprotocol of the client's list (Sec-WebSocket-Protocol) that this server speaks.
std::string pick_subprotocol(std::string_view offered) {
  while (!offered.empty()) {
    const auto comma = offered.find(',');
    std::string_view p = offered.substr(0, comma);
    while (!p.empty() && (p.front() == ' ' || p.front() == '\t')) p.remove_prefix(1);
    while (!p.empty() && (p.back() == ' ' || p.back() == '\t')) p.remove_suffix(1);
    for (const char* s : kSubprotocols)
      if (p == s) return s;
    if (comma == std::string_view::npos) break;
    offered.remove_prefix(comma + 1);
  }
  return "";
}

}  // namespace

std::string server_info_json(const std::string& name, const std::string& session_id) {
  std::string s = "{\"op\":\"serverInfo\",\"name\":";
  append_json_string(s, name);
  s += ",\"capabilities\":[],\"supportedEncodings\":[\"cdr\",\"json\"],\"metadata\":{},\"sessionId\":";
  append_json_string(s, session_id);
  return s + "}";
}

std::string advertise_json(const std::vector<FoxgloveChannel>& channels) {
  std::string s = "{\"op\":\"advertise\",\"channels\":[";
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const auto& c = channels[i];
    s += i ? ",{\"id\":" : "{\"id\":";
    s += std::to_string(c.id);
    for (const auto& [key, value] : {std::pair<const char*, const std::string*>{"topic", &c.topic},
                                     {"encoding", &c.encoding},
                                     {"schemaName", &c.schema_name},
                                     {"schema", &c.schema},
                                     {"schemaEncoding", &c.schema_encoding}}) {
      s += ",\"";
      s += key;
      s += "\":";
      append_json_string(s, *value);
    }
    s += '}';
  }
  return s + "]}";
}

std::string status_json(int level, const std::string& message) {
  std::string s = "{\"op\":\"status\",\"level\":" + std::to_string(level) + ",\"message\":";
  append_json_string(s, message);
  return s + "}";
}

std::string message_data_frame(std::uint32_t subscription, std::uint64_t timestamp_ns, std::string_view payload) {
  std::string f;
  f.reserve(13 + payload.size());
  f += '\x01';
  put_le(f, subscription, 4);
  put_le(f, timestamp_ns, 8);
  f.append(payload);
  return f;
}

// ---- the server: every member below is touched on the I/O thread only, except the atomics
// and what `mu` guards ----

struct FoxgloveServer::Impl : std::enable_shared_from_this<FoxgloveServer::Impl> {
  struct Session;

  net::io_context io;
  tcp::acceptor acceptor{io};
  std::thread thread;
  std::string name;
  std::vector<FoxgloveChannel> channels;
  std::map<std::uint32_t, std::pair<std::uint64_t, std::shared_ptr<const std::string>>> latched;
  std::set<std::shared_ptr<Session>> sessions;
  mutable std::mutex mu;
  std::map<std::uint32_t, int> subscribers;  // channel -> subscriptions (guarded by mu)
  std::atomic<std::uint64_t> connections{0}, messages{0}, bytes{0}, dropped{0}, bad{0};
  std::atomic<std::size_t> clients{0};
  std::mt19937_64 rng{std::random_device{}()};

  void subscribe_count(std::uint32_t channel, int delta) {
    std::lock_guard<std::mutex> lock(mu);
    if ((subscribers[channel] += delta) <= 0) subscribers.erase(channel);
  }
  bool known(std::uint32_t channel) const {
    for (const auto& c : channels)
      if (c.id == channel) return true;
    return false;
  }
  void accept();
};

struct FoxgloveServer::Impl::Session : std::enable_shared_from_this<Session> {
  Session(tcp::socket socket, std::shared_ptr<Impl> server) : ws(std::move(socket)), impl(std::move(server)) {}

  websocket::stream<beast::tcp_stream> ws;
  std::shared_ptr<Impl> impl;
  beast::flat_buffer buffer;
  http::request<http::string_body> request;
  std::map<std::uint32_t, std::uint32_t> subscriptions;  // subscription id -> channel
  std::deque<std::pair<std::shared_ptr<const std::string>, bool>> queue;  // frame, binary
  std::size_t queued = 0;
  bool open = false;

  void start() {
    ws.next_layer().expires_after(std::chrono::seconds(10));  // the handshake, not the session
    http::async_read(ws.next_layer(), buffer, request, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (!ec) self->handshake();
    });
  }

  void handshake() {
    const auto offered = request[http::field::sec_websocket_protocol];
    const std::string protocol = pick_subprotocol(std::string_view(offered.data(), offered.size()));
    if (!websocket::is_upgrade(request) || protocol.empty()) {
      ++impl->bad;
      auto res = std::make_shared<http::response<http::string_body>>(http::status::bad_request, request.version());
      res->set(http::field::content_type, "text/plain");
      res->body() = "skyforge_monitor speaks the Foxglove WebSocket protocol: connect a WebSocket with subprotocol "
                    "foxglove.websocket.v1 (Foxglove: Open connection, Foxglove WebSocket)\n";
      res->prepare_payload();
      http::async_write(ws.next_layer(), *res, [self = shared_from_this(), res](beast::error_code, std::size_t) {
        beast::error_code ignored;
        self->ws.next_layer().socket().shutdown(tcp::socket::shutdown_both, ignored);
      });
      return;
    }
    ws.next_layer().expires_never();
    ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws.set_option(websocket::stream_base::decorator([protocol](websocket::response_type& res) {
      res.set(http::field::sec_websocket_protocol, protocol);
      res.set(http::field::server, "skyforge_monitor");
    }));
    ws.read_message_max(1 << 20);
    ws.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->opened();
    });
  }

  void opened() {
    open = true;
    impl->sessions.insert(shared_from_this());
    ++impl->connections;
    impl->clients = impl->sessions.size();
    buffer.clear();
    char id[17];
    std::snprintf(id, sizeof id, "%016llx", static_cast<unsigned long long>(impl->rng()));
    send_text(server_info_json(impl->name, id));
    if (!impl->channels.empty()) send_text(advertise_json(impl->channels));
    read();
  }

  void read() {
    ws.async_read(buffer, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->close();
      if (self->ws.got_text()) self->handle(beast::buffers_to_string(self->buffer.data()));
      else ++self->impl->bad;  // client binary frames (client publishing): not offered
      self->buffer.consume(self->buffer.size());
      self->read();
    });
  }

  void handle(const std::string& text) {
    google::protobuf::Struct msg;
    if (!google::protobuf::util::JsonStringToMessage(text, &msg).ok() || !msg.fields().count("op")) {
      ++impl->bad;
      return send_text(status_json(kWarning, "not a JSON object with an op"));
    }
    const std::string op = msg.fields().at("op").string_value();
    auto list = [&](const char* key) -> const google::protobuf::ListValue* {
      auto it = msg.fields().find(key);
      return it == msg.fields().end() || !it->second.has_list_value() ? nullptr : &it->second.list_value();
    };
    if (op == "subscribe" && list("subscriptions")) {
      for (const auto& v : list("subscriptions")->values()) {
        const auto& f = v.struct_value().fields();
        if (!f.count("id") || !f.count("channelId")) continue;
        const auto sub = static_cast<std::uint32_t>(f.at("id").number_value());
        const auto channel = static_cast<std::uint32_t>(f.at("channelId").number_value());
        if (!impl->known(channel)) {
          send_text(status_json(kWarning, "no channel " + std::to_string(channel)));
          continue;
        }
        if (subscriptions.count(sub)) impl->subscribe_count(subscriptions[sub], -1);
        subscriptions[sub] = channel;
        impl->subscribe_count(channel, +1);
        if (auto l = impl->latched.find(channel); l != impl->latched.end())
          send_binary(std::make_shared<const std::string>(message_data_frame(sub, l->second.first, *l->second.second)));
      }
    } else if (op == "unsubscribe" && list("subscriptionIds")) {
      for (const auto& v : list("subscriptionIds")->values()) {
        auto it = subscriptions.find(static_cast<std::uint32_t>(v.number_value()));
        if (it == subscriptions.end()) continue;
        impl->subscribe_count(it->second, -1);
        subscriptions.erase(it);
      }
    } else {
      send_text(status_json(kWarning, "op '" + op + "' is not supported by skyforge_monitor"));
    }
  }

  void send_text(std::string text) { enqueue(std::make_shared<const std::string>(std::move(text)), false); }
  void send_binary(std::shared_ptr<const std::string> frame) {
    if (queued + frame->size() > kMaxQueuedBytes) {
      ++impl->dropped;
      return;
    }
    ++impl->messages;
    impl->bytes += frame->size();
    enqueue(std::move(frame), true);
  }
  void enqueue(std::shared_ptr<const std::string> frame, bool binary) {
    if (!open) return;
    queued += frame->size();
    queue.emplace_back(std::move(frame), binary);
    if (queue.size() == 1) write();
  }
  void write() {
    ws.binary(queue.front().second);
    ws.async_write(net::buffer(*queue.front().first), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->queued -= self->queue.front().first->size();
      self->queue.pop_front();
      if (ec) return self->close();
      if (!self->queue.empty()) self->write();
    });
  }
  void close() {
    if (!open) return;
    open = false;
    for (const auto& [sub, channel] : subscriptions) impl->subscribe_count(channel, -1);
    subscriptions.clear();
    impl->sessions.erase(shared_from_this());
    impl->clients = impl->sessions.size();
  }
};

void FoxgloveServer::Impl::accept() {
  acceptor.async_accept([self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (ec) return;  // the acceptor closed: the server stops
    std::make_shared<Session>(std::move(socket), self)->start();
    self->accept();
  });
}

FoxgloveServer::FoxgloveServer(const std::string& host_port, std::string name) : impl_(std::make_shared<Impl>()) {
  impl_->name = std::move(name);
  const HostPort where = parse_host_port(host_port, "--foxglove");
  try {
    tcp::resolver resolver(impl_->io);
    const auto endpoints = resolver.resolve(where.host, std::to_string(where.port), tcp::resolver::passive);
    const tcp::endpoint at = endpoints.begin()->endpoint();
    impl_->acceptor.open(at.protocol());
    impl_->acceptor.set_option(net::socket_base::reuse_address(true));
    impl_->acceptor.bind(at);
    impl_->acceptor.listen();
  } catch (const boost::system::system_error& e) {
    throw UsageError("--foxglove " + host_port + ": cannot listen there: " + e.code().message());
  }
  impl_->accept();
  impl_->thread = std::thread([impl = impl_] { impl->io.run(); });
}

FoxgloveServer::~FoxgloveServer() {
  net::post(impl_->io, [impl = impl_] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
    for (const auto& s : std::set<std::shared_ptr<Impl::Session>>(impl->sessions)) {
      s->close();
      s->ws.next_layer().socket().close(ignored);
    }
  });
  impl_->io.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  // The handlers still queued hold the Impl; dropping them here releases it (and their sessions).
  impl_->sessions.clear();
  impl_->io.restart();
  impl_->io.poll();
}

std::string FoxgloveServer::host() const { return impl_->acceptor.local_endpoint().address().to_string(); }
std::uint16_t FoxgloveServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void FoxgloveServer::advertise(const std::vector<FoxgloveChannel>& channels) {
  net::post(impl_->io, [impl = impl_, channels] {
    for (const auto& c : channels) impl->channels.push_back(c);
    const std::string json = advertise_json(channels);
    for (const auto& s : impl->sessions) s->send_text(json);
  });
}

std::set<std::uint32_t> FoxgloveServer::subscribed() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::set<std::uint32_t> out;
  for (const auto& [channel, n] : impl_->subscribers) out.insert(channel);
  return out;
}

void FoxgloveServer::publish(std::uint32_t channel, std::uint64_t timestamp_ns, std::string_view payload, bool latch) {
  if (!latch) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    if (!impl_->subscribers.count(channel)) return;  // nobody listens: not even a copy
  }
  auto body = std::make_shared<const std::string>(payload);
  net::post(impl_->io, [impl = impl_, channel, timestamp_ns, body, latch] {
    if (latch) impl->latched[channel] = {timestamp_ns, body};
    for (const auto& s : impl->sessions)
      for (const auto& [sub, ch] : s->subscriptions)
        if (ch == channel) s->send_binary(std::make_shared<const std::string>(message_data_frame(sub, timestamp_ns, *body)));
  });
}

FoxgloveServer::Counters FoxgloveServer::counters() const {
  return {impl_->clients.load(), impl_->connections.load(), impl_->messages.load(), impl_->bytes.load(),
          impl_->dropped.load(), impl_->bad.load()};
}

}  // namespace skyforge::monitor
