// A Foxglove WebSocket server (https://github.com/foxglove/ws-protocol, docs/spec.md, the
// protocol Foxglove's "Foxglove WebSocket" connection speaks) on Boost.Beast: the transport and
// the protocol only, no DDS (foxglove_bridge.h feeds it).
//
// A client connects with subprotocol `foxglove.websocket.v1` (or `foxglove.sdk.v1`, which newer
// clients offer; the server answers with the first of the client's list it speaks; a client
// offering neither gets HTTP 400). It receives `serverInfo` and an `advertise` of every channel
// (text frames, JSON), may `subscribe` and `unsubscribe` (JSON), and gets binary `messageData`
// frames (opcode 1, u32 subscription id, u64 timestamp ns, the payload) for what it subscribes
// to. A latched channel's newest message is also sent to each new subscriber. Unknown ops and
// channels get a `status` warning; a malformed frame is counted and ignored.
//
// Everything network runs on one I/O thread of its own: publish() only copies the payload and
// posts it there, so the caller never waits on a client. A client whose send queue holds more
// than 32 MB (a slow link) has further messages dropped and counted, not buffered without bound;
// a client that goes away takes only its own session with it.
#pragma once

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace skyforge::monitor {

struct FoxgloveChannel {
  std::uint32_t id = 0;
  std::string topic;
  std::string encoding;         // e.g. cdr, json
  std::string schema_name;      // e.g. skyforge::msg::ActorStats, foxglove.SceneUpdate
  std::string schema;           // the schema's text
  std::string schema_encoding;  // e.g. omgidl, jsonschema
};

class FoxgloveServer {
 public:
  struct Counters {
    std::size_t clients = 0;          // connected now
    std::uint64_t connections = 0;    // accepted since the start
    std::uint64_t messages = 0;       // messageData frames queued to clients
    std::uint64_t bytes = 0;
    std::uint64_t dropped = 0;        // not queued: a client's queue was full
    std::uint64_t bad_requests = 0;   // malformed client frames, refused handshakes
  };

  // Listens on `host_port` ([HOST:]PORT, host 127.0.0.1 by default; PORT 0 takes a free one)
  // and starts the I/O thread. Throws std::invalid_argument for a malformed value and
  // std::runtime_error when it cannot listen there (the message says why).
  FoxgloveServer(const std::string& host_port, std::string name);
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  std::string host() const;
  std::uint16_t port() const;
  // Adds channels (ids unique), advertised to the clients connected now and to later ones.
  void advertise(const std::vector<FoxgloveChannel>& channels);
  // The channels at least one client subscribes to (thread-safe).
  std::set<std::uint32_t> subscribed() const;
  // Sends `payload` to every subscriber of `channel`; with `latch` it is also kept and sent to
  // each later subscriber. Thread-safe, never blocks on a client.
  void publish(std::uint32_t channel, std::uint64_t timestamp_ns, std::string_view payload, bool latch = false);
  Counters counters() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

// The JSON of the protocol's text frames (pure; foxglove_server.cpp sends them).
std::string server_info_json(const std::string& name, const std::string& session_id);
std::string advertise_json(const std::vector<FoxgloveChannel>& channels);
std::string status_json(int level, const std::string& message);
// A binary messageData frame: opcode 1, subscription id and timestamp (little endian), payload.
std::string message_data_frame(std::uint32_t subscription, std::uint64_t timestamp_ns, std::string_view payload);

}  // namespace skyforge::monitor
