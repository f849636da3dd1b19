#include "skyforge/monitor/listen_address.h"

#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "skyforge/monitor/monitor_node.h"

namespace skyforge::monitor {

// getaddrinfo for a listening socket: nullptr when it fails, with the reason in `why`.
namespace {

addrinfo* resolve(const HostPort& hp, std::string& why) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(hp.port);
  const int rc = ::getaddrinfo(hp.host.c_str(), port.c_str(), &hints, &res);
  if (rc != 0) {
    why = ::gai_strerror(rc);
    return nullptr;
  }
  return res;
}

// Why a server could not listen there (httplib reports only false): the same bind again, for errno.
}  // namespace

std::string bind_problem(const HostPort& hp) {
  std::string why;
  addrinfo* res = resolve(hp, why);
  if (!res) return why;
  why = "unknown error";
  for (addrinfo* a = res; a; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype, a->ai_protocol);
    if (fd < 0) {
      why = std::strerror(errno);
      continue;
    }
    int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    const bool ok = ::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, 1) == 0;
    if (!ok) why = std::strerror(errno);
    ::close(fd);
    if (ok) {
      why = "it was taken in the meantime";
      break;
    }
  }
  ::freeaddrinfo(res);
  return why;
}

HostPort parse_host_port(const std::string& text, const std::string& option) {
  HostPort hp{"127.0.0.1", 0};
  std::string port = text;
  const auto colon = text.rfind(':');
  if (colon != std::string::npos) {
    hp.host = text.substr(0, colon);
    port = text.substr(colon + 1);
    if (hp.host.size() >= 2 && hp.host.front() == '[' && hp.host.back() == ']') hp.host = hp.host.substr(1, hp.host.size() - 2);
    if (hp.host.empty()) hp.host = "127.0.0.1";
  }
  const bool digits = !port.empty() && port.size() <= 5 && port.find_first_not_of("0123456789") == std::string::npos;
  if (!digits || std::stoi(port) > 65535)
    throw UsageError(option + " '" + text + "': expected [HOST:]PORT with PORT 0..65535 (e.g. 127.0.0.1:8080)");
  hp.port = std::stoi(port);
  std::string why;
  addrinfo* res = resolve(hp, why);
  if (!res) throw UsageError(option + " '" + text + "': cannot resolve host '" + hp.host + "': " + why);
  ::freeaddrinfo(res);
  return hp;
}

}  // namespace skyforge::monitor
