// Logging setup shared by every executable (spdlog). Libraries log through spdlog's default
// logger; only executables call init_logging.
#pragma once

#include <string>

namespace skyforge {

// level: trace, debug, info, warn, error, critical, off. Throws std::invalid_argument otherwise.
void init_logging(const std::string& level = "info");

}  // namespace skyforge
