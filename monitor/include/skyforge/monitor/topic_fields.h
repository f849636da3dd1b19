// Every Skyforge message type (its fields: `fields()` in monitor_state.h, the table generated
// from the IDL), the type of each topic, and one sample as one line of JSON: what
// `skyforge_monitor --echo` prints. Pure: no DDS entities, no clock (tests/dds/topic_json_test.cpp).
//
// JSON: an object with the IDL's field names (snake_case, as protobuf's JSON printer with
// preserve_proto_field_names), integers as numbers (64-bit ones exactly as decimal digits, so a
// tool that reads numbers as doubles may round ids above 2^53), floating point in the shortest
// form that reads back to the same value, NaN and infinities as null. A sequence longer than
// kJsonSummaryAbove is summarised as {"n":..,"min":..,"max":..,"mean":..,"head":[first 4]}
// unless `full`.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include <spdlog/fmt/fmt.h>

#include "skyforge/common/json_text.h"
#include "skyforge/monitor/monitor_state.h"
#include "skyforge/idl/skyforge.h"

namespace skyforge::monitor {

// Every message type, in the order of the README's topic table.
using AllMessageTypes =
    std::tuple<msg::TransitionBatch, msg::EpisodeBatch, msg::ReplayFlow, msg::SampleRequest, msg::SampleBatch,
               msg::PriorityUpdate, msg::PolicyWeights, msg::CurriculumStage, msg::ActorStats, msg::ReplayStats,
               msg::LearnerStats, msg::Evaluation>;

template <class T>
struct TypeTag {
  using type = T;
};

// Calls f(TypeTag<T>{}) for each message type T, in AllMessageTypes' order.
template <class F>
void for_each_type(F&& f) {
  std::apply([&](auto... t) { (f(TypeTag<decltype(t)>{}), ...); }, AllMessageTypes{});
}

inline constexpr std::size_t kJsonSummaryAbove = 8;

// One JSON object built field by field (see the file comment for the format).
class JsonObject {
 public:
  explicit JsonObject(bool full = false) : full_(full) {}

  template <class V>
  JsonObject& field(const char* name, const V& v) {
    out_ += first_ ? "{" : ",";
    first_ = false;
    append_string(name);
    out_ += ':';
    append(v);
    return *this;
  }
  // A value already in JSON form (a nested object).
  JsonObject& raw(const char* name, const std::string& json) {
    out_ += first_ ? "{" : ",";
    first_ = false;
    append_string(name);
    out_ += ':';
    out_ += json;
    return *this;
  }
  std::string str() const { return first_ ? "{}" : out_ + "}"; }

 private:
  void append_string(const std::string& s) { append_json_string(out_, s); }
  void append(bool v) { out_ += v ? "true" : "false"; }
  void append(const std::string& v) { append_string(v); }
  void append(const char* v) { append_string(v); }
  template <class V>
  std::enable_if_t<std::is_arithmetic_v<V>> append(V v) {
    if constexpr (std::is_floating_point_v<V>) {
      if (!std::isfinite(v)) {
        out_ += "null";
        return;
      }
      out_ += fmt::format("{}", v);
    } else if constexpr (sizeof(V) == 1) {
      out_ += std::to_string(static_cast<unsigned>(v));  // octet: a number, not a character
    } else {
      out_ += std::to_string(v);
    }
  }
  template <class V>
  void append(const std::vector<V>& v) {
    if (full_ || v.size() <= kJsonSummaryAbove) {
      out_ += '[';
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (i) out_ += ',';
        append(v[i]);
      }
      out_ += ']';
      return;
    }
    double lo = static_cast<double>(v[0]), hi = lo, sum = 0;
    for (const auto& x : v) {
      const double d = static_cast<double>(x);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
      sum += d;
    }
    JsonObject s;
    s.field("n", v.size()).field("min", lo).field("max", hi).field("mean", sum / static_cast<double>(v.size()));
    out_ += s.str();
    out_.pop_back();  // reopen it for the head
    out_ += ",\"head\":[";
    for (std::size_t i = 0; i < 4; ++i) {
      if (i) out_ += ',';
      append(v[i]);
    }
    out_ += "]}";
  }

  std::string out_;
  bool first_ = true;
  bool full_;
};

// One sample as one JSON object.
template <class T>
std::string sample_json(const T& s, bool full = false) {
  JsonObject o(full);
  fields(s, [&](const char* name, const auto& v) { o.field(name, v); });
  return o.str();
}

}  // namespace skyforge::monitor
