// One JSON string literal, appended: the escaping every JSON Skyforge writes by hand shares (the
// monitor's dashboard history and state and topic lines, the sweep's sweep.json, the toolpath
// tool's summary).
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace skyforge {

inline void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  out += '"';
}

}  // namespace skyforge
