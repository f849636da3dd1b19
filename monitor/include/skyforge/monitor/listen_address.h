// Where a server of the monitor listens (--http, --foxglove): [HOST:]PORT parsed and checked.
#pragma once

#include <string>

namespace skyforge::monitor {

struct HostPort {
  std::string host;
  int port = 0;
};
// "PORT", ":PORT", "HOST:PORT" or "[V6ADDR]:PORT"; the host defaults to 127.0.0.1 (only this
// machine: neither server has authentication); port 0 takes any free port. Throws UsageError
// naming `option` when the text is malformed or the host does not resolve.
HostPort parse_host_port(const std::string& text, const std::string& option);

// Why listening on `hp` fails (binds once more for the errno), for an error message.
std::string bind_problem(const HostPort& hp);

}  // namespace skyforge::monitor
