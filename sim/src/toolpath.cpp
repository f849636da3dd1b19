#include "skyforge/sim/toolpath.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <optional>
#include <sstream>

namespace skyforge::sim {
namespace {

using Vec3 = Eigen::Vector3d;

constexpr double kInch = 25.4;       // mm
constexpr double kSameXY = 1e-6;     // mm: an arc ending this close to its start is a full circle
constexpr double kMaxArcStep = std::numbers::pi / 2;  // rad: at least 4 chords per full circle

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return std::string(s.substr(a, b - a));
}

bool is_letter(char c) { return std::isalpha(static_cast<unsigned char>(c)) != 0; }
bool is_digit(char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }
bool is_space(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }
char upper(char c) { return static_cast<char>(std::toupper(static_cast<unsigned char>(c))); }

// A strict decimal number (what G-code and the CSV format allow): optional sign, digits with an
// optional fraction, at least one digit, no exponent. Returns the characters used, 0 if none.
std::size_t scan_number(std::string_view s, std::size_t i) {
  std::size_t j = i, digits = 0;
  if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
  while (j < s.size() && is_digit(s[j])) ++j, ++digits;
  if (j < s.size() && s[j] == '.') {
    ++j;
    while (j < s.size() && is_digit(s[j])) ++j, ++digits;
  }
  return digits == 0 ? 0 : j - i;
}

double number_value(std::string_view text) {
  if (!text.empty() && text[0] == '+') text.remove_prefix(1);
  double v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size()) return std::nan("");
  return v;
}

// One whole field of a CSV row or a comment's value as a finite number, or nothing: decimal,
// with an exponent allowed (what the CSV writer writes below 1e-4 and from 1e16 on).
std::optional<double> parse_field(std::string_view text) {
  const std::string t = trim(text);
  std::string_view u(t);
  if (!u.empty() && u[0] == '+') u.remove_prefix(1);
  if (u.empty() || !(is_digit(u[0]) || u[0] == '-' || u[0] == '.')) return std::nullopt;  // no "inf", "nan"
  double v = 0;
  const auto r = std::from_chars(u.data(), u.data() + u.size(), v, std::chars_format::general);
  if (r.ec != std::errc() || r.ptr != u.data() + u.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

const char* to_string(LayerSource s) {
  switch (s) {
    case LayerSource::kNone: return "none";
    case LayerSource::kZ: return "z";
    case LayerSource::kComments: return "comments";
    case LayerSource::kCsvColumn: return "csv";
  }
  return "?";
}

void Bounds::add(const Vec3& p) {
  if (empty) {
    min = max = p;
    empty = false;
  } else {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
}

int Toolpath::extruding_segments() const {
  return static_cast<int>(std::count_if(segments.begin(), segments.end(), [](const ToolpathSegment& s) { return s.extruding; }));
}

namespace {

void check_options(const ToolpathOptions& o) {
  auto bad = [](const std::string& what) { throw ToolpathError("toolpath options: " + what, 0); };
  if (!(o.scale > 0) || !std::isfinite(o.scale)) bad("scale must be a finite number > 0");
  if (!(o.print_speed >= 0) || !std::isfinite(o.print_speed)) bad("print speed must be >= 0");
  if (!(o.travel_speed >= 0) || !std::isfinite(o.travel_speed)) bad("travel speed must be >= 0");
  if (!(o.chord_tolerance_mm > 0) || !std::isfinite(o.chord_tolerance_mm)) bad("chord tolerance must be > 0");
  if (!(o.arc_radius_tolerance_mm >= 0) || !std::isfinite(o.arc_radius_tolerance_mm))
    bad("arc radius tolerance must be >= 0");
  if (!(o.layer_z_tolerance_mm >= 0) || !std::isfinite(o.layer_z_tolerance_mm)) bad("layer Z tolerance must be >= 0");
}

// Segments in metres into a Toolpath, with the speed overrides and the layer rule of the header.
class PathBuilder {
 public:
  PathBuilder(const ToolpathOptions& o, double layer_z_tolerance_m) : o_(o), z_tol_(layer_z_tolerance_m) {}

  // A layer marker (a slicer's layer comment, a change of the CSV layer column).
  void mark_layer(LayerSource source) {
    marker_source_ = source;
    armed_ = true;
  }

  void add(const Vec3& a, const Vec3& b, bool extruding, double e_per_m, double speed, int line) {
    ToolpathSegment s;
    s.start = a;
    s.end = b;
    s.extruding = extruding;
    s.e_per_m = extruding ? e_per_m : 0.0;
    s.speed = extruding ? (o_.print_speed > 0 ? o_.print_speed : speed) : (o_.travel_speed > 0 ? o_.travel_speed : speed);
    s.line = line;
    const int index = static_cast<int>(p_.segments.size());
    if (extruding) {
      bool start = false;
      if (p_.layers.empty()) {
        start = true;
      } else if (marker_source_ != LayerSource::kNone) {
        start = armed_;
      } else {
        start = std::fabs(b.z() - layer_z_) > z_tol_;
      }
      if (start) begin_layer(index, b.z());
      if (marker_source_ != LayerSource::kNone) armed_ = false;
      last_extruding_ = index;
    }
    s.layer = static_cast<int>(p_.layers.size()) - 1;
    p_.segments.push_back(s);
  }

  Toolpath finish() {
    if (!p_.layers.empty()) {
      p_.layers.back().last_segment = static_cast<int>(p_.segments.size()) - 1;
      p_.layer_source = marker_source_ != LayerSource::kNone && marker_used_ ? marker_source_ : LayerSource::kZ;
    }
    for (const ToolpathSegment& s : p_.segments) {
      const double len = s.length();
      p_.bounds.add(s.start);
      p_.bounds.add(s.end);
      if (s.extruding) {
        p_.extrude_length += len;
        p_.extruded_e += s.e_per_m * len;
        p_.extrude_bounds.add(s.start);
        p_.extrude_bounds.add(s.end);
        if (s.layer >= 0) p_.layers[static_cast<std::size_t>(s.layer)].extrude_length += len;
      } else {
        p_.travel_length += len;
      }
    }
    return std::move(p_);
  }

 private:
  // A new layer from `index` on; the segments since the previous layer's last extrusion (the
  // travel to this one) move into it.
  void begin_layer(int index, double z) {
    const int first = p_.layers.empty() ? 0 : last_extruding_ + 1;
    if (!p_.layers.empty()) p_.layers.back().last_segment = first - 1;
    ToolpathLayer l;
    l.index = static_cast<int>(p_.layers.size());
    l.z = z;
    l.first_segment = first;
    l.last_segment = index;
    p_.layers.push_back(l);
    for (int k = first; k < index; ++k) p_.segments[static_cast<std::size_t>(k)].layer = l.index;
    layer_z_ = z;
    if (marker_source_ != LayerSource::kNone) marker_used_ = true;
  }

  const ToolpathOptions& o_;
  double z_tol_;
  Toolpath p_;
  LayerSource marker_source_ = LayerSource::kNone;
  bool armed_ = false, marker_used_ = false;
  double layer_z_ = 0.0;
  int last_extruding_ = -1;
};

// One word of a G-code line: a letter and its number (has_value false for a bare letter).
struct Word {
  char letter = 0;
  bool has_value = false;
  double value = 0.0;
  std::string text;  // as written, e.g. "X1.5"
};

class GcodeReader {
 public:
  GcodeReader(const ToolpathOptions& o, std::string_view source)
      : o_(o), source_(source), k_(o.scale / 1000.0), builder_(o, o.layer_z_tolerance_mm * o.scale / 1000.0) {}

  void read_line(std::string_view raw) {
    ++line_;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    text_ = std::string(raw);
    std::string code;
    code.reserve(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      const char c = raw[i];
      if (c == ';') {
        layer_comment(raw.substr(i + 1));
        break;
      }
      if (c == '(') {
        const std::size_t close = raw.find(')', i + 1);
        if (close == std::string_view::npos) fail("unclosed '(' comment");
        code += ' ';
        i = close;
        continue;
      }
      code += c;
    }
    const std::size_t star = code.find('*');  // a host's checksum
    if (star != std::string::npos) code.resize(star);
    const std::string t = trim(code);
    if (t.empty() || t == "%") return;
    command(t);
  }

  Toolpath finish() {
    Toolpath p = builder_.finish();
    p.lines = line_;
    p.unknown_commands = std::move(unknown_);
    p.retractions = retractions_;
    p.unretractions = unretractions_;
    p.arcs = arcs_;
    return p;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw ToolpathError(std::string(source_) + ":" + std::to_string(line_) + ": " + what + " in '" + text_ + "'", line_);
  }

  // ";LAYER_CHANGE", ";LAYER:<n>", ";Z:<z>" (leading spaces allowed).
  void layer_comment(std::string_view c) {
    const std::string t = trim(c);
    auto value_after = [&t](std::string_view prefix) {
      return t.size() > prefix.size() && t.compare(0, prefix.size(), prefix) == 0 &&
             parse_field(std::string_view(t).substr(prefix.size())).has_value();
    };
    if (t == "LAYER_CHANGE" || value_after("LAYER:") || value_after("Z:")) builder_.mark_layer(LayerSource::kComments);
  }

  // Words of `t` from position `i` on.
  std::vector<Word> words(const std::string& t, std::size_t i) const {
    std::vector<Word> out;
    while (i < t.size()) {
      if (is_space(t[i])) {
        ++i;
        continue;
      }
      if (!is_letter(t[i])) fail(std::string("unexpected character '") + t[i] + "'");
      Word w;
      w.letter = upper(t[i]);
      const std::size_t n = scan_number(t, i + 1);
      const std::size_t end = i + 1 + n;
      if (n == 0 && i + 1 < t.size() && !is_space(t[i + 1]) && !is_letter(t[i + 1]))
        fail(std::string("parameter ") + w.letter + " has no number");
      if (n > 0) {
        if (end < t.size() && !is_space(t[end]) && !is_letter(t[end])) {
          std::size_t e = end;
          while (e < t.size() && !is_space(t[e])) ++e;
          fail("malformed number '" + t.substr(i, e - i) + "'");
        }
        w.has_value = true;
        w.value = number_value(std::string_view(t).substr(i + 1, n));
        if (!std::isfinite(w.value)) fail("malformed number '" + t.substr(i, end - i) + "'");
      }
      w.text = t.substr(i, end - i);
      out.push_back(std::move(w));
      i = end;
    }
    return out;
  }

  void command(const std::string& t) {
    std::size_t i = 0;
    // A leading line number N<n>.
    if (upper(t[0]) == 'N' && t.size() > 1 && is_digit(t[1])) {
      i = 1;
      while (i < t.size() && is_digit(t[i])) ++i;
      while (i < t.size() && is_space(t[i])) ++i;
      if (i == t.size()) return;
    }
    if (!is_letter(t[i])) fail("expected a command word");
    // An extended command (Klipper's PRINT_START, EXCLUDE_OBJECT_DEFINE ...): a name, counted.
    if (i + 1 < t.size() && (is_letter(t[i + 1]) || t[i + 1] == '_')) {
      std::size_t e = i;
      while (e < t.size() && !is_space(t[e])) ++e;
      std::string name = t.substr(i, e - i);
      for (char& c : name) c = upper(c);
      ++unknown_[name];
      return;
    }
    const char letter = upper(t[i]);
    const std::size_t n = scan_number(t, i + 1);
    const std::size_t end = i + 1 + n;
    if (n == 0) fail(std::string("command letter ") + letter + " has no number");
    if (end < t.size() && !is_space(t[end]) && !is_letter(t[end])) {
      std::size_t e = end;
      while (e < t.size() && !is_space(t[e])) ++e;
      fail("malformed command word '" + t.substr(i, e - i) + "'");
    }
    const std::string num = t.substr(i + 1, n);
    const double v = number_value(num);
    const bool integral = num.find('.') == std::string::npos && v >= 0 && v < 1e6;
    const std::string name = std::string(1, letter) + (integral ? std::to_string(static_cast<long>(v)) : num);
    const int code = integral ? static_cast<int>(v) : -1;

    auto known = [&](char l, std::initializer_list<int> codes) {
      return letter == l && std::find(codes.begin(), codes.end(), code) != codes.end();
    };
    if (!known('G', {0, 1, 2, 3, 17, 18, 19, 20, 21, 28, 90, 91, 92}) && !known('M', {82, 83})) {
      ++unknown_[name];  // parameters unread: M117 takes free text
      return;
    }
    const std::vector<Word> ws = words(t, end);
    if (letter == 'M') {
      check_params(name, ws, "");
      abs_e_ = code == 82;
      return;
    }
    switch (code) {
      case 0:
      case 1: linear(name, ws); break;
      case 2:
      case 3: arc(name, ws, code == 2); break;
      case 17: check_params(name, ws, ""); break;
      case 18:
      case 19: fail("only the XY plane (G17) is supported, not " + name);
      case 20:
      case 21:
        check_params(name, ws, "");
        units_ = code == 20 ? kInch : 1.0;
        break;
      case 28: home(name, ws); break;
      case 90:
      case 91:
        check_params(name, ws, "");
        abs_xyz_ = abs_e_ = code == 90;
        break;
      case 92: set_position(name, ws); break;
      default: break;
    }
  }

  // Checks a supported command's parameters: bare letters among the used ones are errors unless
  // `bare_ok`, a letter given twice is an error, the ones it does not use are counted ("G1 S").
  void check_params(const std::string& name, const std::vector<Word>& ws, std::string_view used, bool bare_ok = false) {
    for (const Word& w : ws)
      if (used.find(w.letter) != std::string_view::npos && !w.has_value && !bare_ok)
        fail(std::string("parameter ") + w.letter + " has no number");
    for (std::size_t a = 0; a < ws.size(); ++a)
      for (std::size_t b = a + 1; b < ws.size(); ++b)
        if (ws[a].letter == ws[b].letter) fail(std::string("parameter ") + ws[a].letter + " given twice");
    for (const Word& w : ws)
      if (used.find(w.letter) == std::string_view::npos) ++unknown_[name + " " + w.letter];
  }

  const Word* find(const std::vector<Word>& ws, char letter) const {
    for (const Word& w : ws)
      if (w.letter == letter) return &w;
    return nullptr;
  }

  // The target of a move in machine millimetres, and the E change; updates F and E.
  Vec3 target(const std::vector<Word>& ws, double& de) {
    Vec3 p = pos_;
    for (int a = 0; a < 3; ++a)
      if (const Word* w = find(ws, "XYZ"[a])) p[a] = abs_xyz_ ? w->value * units_ + offset_[a] : pos_[a] + w->value * units_;
    de = 0.0;
    if (const Word* w = find(ws, 'E')) {
      const double e = w->value * units_;
      de = abs_e_ ? e - e_ : e;
      e_ = abs_e_ ? e : e_ + e;
    }
    if (const Word* w = find(ws, 'F')) {
      if (!(w->value > 0)) fail("feed rate " + w->text + " must be > 0");
      feed_ = w->value * units_;
    }
    return p;
  }

  double speed() const { return feed_ * k_ / 60.0; }

  void count_e(double de, bool moves) {
    if (de < 0) ++retractions_;
    if (de > 0 && !moves) ++unretractions_;
  }

  void linear(const std::string& name, const std::vector<Word>& ws) {
    check_params(name, ws, "XYZEF");
    double de = 0;
    const Vec3 to = target(ws, de);
    const double len_mm = (to - pos_).norm();
    count_e(de, len_mm > 0);
    if (len_mm > 0) {
      const bool extruding = de > 0;
      builder_.add(pos_ * k_, to * k_, extruding, extruding ? de / (len_mm * k_) : 0.0, speed(), line_);
    }
    pos_ = to;
  }

  void arc(const std::string& name, const std::vector<Word>& ws, bool clockwise) {
    if (find(ws, 'P')) fail(name + " P (extra turns) is not supported");
    check_params(name, ws, "XYZEFIJR");
    const Word* wi = find(ws, 'I');
    const Word* wj = find(ws, 'J');
    const Word* wr = find(ws, 'R');
    if (!wi && !wj && !wr) fail(name + " needs I and J (the centre) or R (the radius)");
    if (wr && (wi || wj)) fail(name + " has both I/J and R");
    ++arcs_;
    double de = 0;
    const Vec3 from = pos_;
    const Vec3 to = target(ws, de);
    const Eigen::Vector2d s(from.x(), from.y()), e(to.x(), to.y());
    const double chord = (e - s).norm();
    Eigen::Vector2d c;
    bool full = false;
    if (wr) {
      const double r = std::fabs(wr->value * units_);
      if (!(r > 0)) fail(name + " R must not be 0");
      if (chord < kSameXY) fail(name + " with R cannot end where it starts (a full circle needs I J)");
      if (chord / 2 > r + o_.arc_radius_tolerance_mm)
        fail(name + " R " + mm_text(r) + " mm is too small for a chord of " + mm_text(chord) + " mm");
      const double h = std::sqrt(std::max(0.0, r * r - chord * chord / 4));
      const double side = (clockwise != (wr->value < 0)) ? -1.0 : 1.0;  // Marlin's rule
      const Eigen::Vector2d d = (e - s) / chord;
      c = (s + e) / 2 + side * h * Eigen::Vector2d(-d.y(), d.x());
    } else {
      c = s + Eigen::Vector2d(wi ? wi->value * units_ : 0.0, wj ? wj->value * units_ : 0.0);
      full = chord < kSameXY;
    }
    const double r0 = (s - c).norm(), r1 = (e - c).norm();
    if (!(r0 > 0)) fail(name + " has a zero radius");
    if (std::fabs(r1 - r0) > std::max(o_.arc_radius_tolerance_mm, 1e-3 * r0))
      fail(name + " radius to the start " + mm_text(r0) + " mm and to the end " + mm_text(r1) + " mm differ");
    const double a0 = std::atan2(s.y() - c.y(), s.x() - c.x());
    const double a1 = std::atan2(e.y() - c.y(), e.x() - c.x());
    double sweep = 2 * std::numbers::pi;
    if (!full) {
      sweep = clockwise ? a0 - a1 : a1 - a0;
      while (sweep <= 0) sweep += 2 * std::numbers::pi;
      while (sweep > 2 * std::numbers::pi) sweep -= 2 * std::numbers::pi;
    }
    const double r = std::max(r0, r1), tol = o_.chord_tolerance_mm;
    const double step = tol < r ? std::min(kMaxArcStep, 2 * std::acos(1 - tol / r)) : kMaxArcStep;
    const int n = std::max(1, static_cast<int>(std::ceil(sweep / step - 1e-9)));
    const double dir = clockwise ? -1.0 : 1.0;
    std::vector<Vec3> pts;
    pts.reserve(static_cast<std::size_t>(n) + 1);
    pts.push_back(from);
    for (int i = 1; i < n; ++i) {
      const double f = static_cast<double>(i) / n;
      const double a = a0 + dir * sweep * f, ri = r0 + (r1 - r0) * f;
      pts.emplace_back(c.x() + ri * std::cos(a), c.y() + ri * std::sin(a), from.z() + (to.z() - from.z()) * f);
    }
    pts.push_back(to);
    double len_mm = 0;
    for (std::size_t i = 1; i < pts.size(); ++i) len_mm += (pts[i] - pts[i - 1]).norm();
    count_e(de, true);
    const bool extruding = de > 0;
    const double e_per_m = extruding ? de / (len_mm * k_) : 0.0;
    for (std::size_t i = 1; i < pts.size(); ++i)
      if ((pts[i] - pts[i - 1]).norm() > 0) builder_.add(pts[i - 1] * k_, pts[i] * k_, extruding, e_per_m, speed(), line_);
    pos_ = to;
  }

  // G28: a travel to the machine origin on the named axes (all when none is named).
  void home(const std::string& name, const std::vector<Word>& ws) {
    check_params(name, ws, "XYZ", true);
    bool any = false;
    for (const Word& w : ws) any = any || std::strchr("XYZ", w.letter) != nullptr;
    Vec3 to = pos_;
    for (int a = 0; a < 3; ++a) {
      if (!any || find(ws, "XYZ"[a])) {
        to[a] = 0.0;
        offset_[a] = 0.0;
      }
    }
    if ((to - pos_).norm() > 0) builder_.add(pos_ * k_, to * k_, false, 0.0, speed(), line_);
    pos_ = to;
  }

  void set_position(const std::string& name, const std::vector<Word>& ws) {
    check_params(name, ws, "XYZE");
    if (ws.empty()) {
      offset_ = pos_;
      e_ = 0.0;
      return;
    }
    for (int a = 0; a < 3; ++a)
      if (const Word* w = find(ws, "XYZ"[a])) offset_[a] = pos_[a] - w->value * units_;
    if (const Word* w = find(ws, 'E')) e_ = w->value * units_;
  }

  static std::string mm_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
  }

  const ToolpathOptions& o_;
  std::string_view source_;
  double k_;  // mm -> m
  PathBuilder builder_;
  int line_ = 0;
  std::string text_;
  Vec3 pos_ = Vec3::Zero();     // machine position, mm
  Vec3 offset_ = Vec3::Zero();  // G92: machine = programmed + offset, mm
  double e_ = 0.0;              // programmed E, mm
  double feed_ = 0.0;           // mm/min, 0: not set
  double units_ = 1.0;          // mm per programmed unit
  bool abs_xyz_ = true, abs_e_ = true;
  int retractions_ = 0, unretractions_ = 0, arcs_ = 0;
  std::map<std::string, int> unknown_;
};

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t a = 0;
  while (true) {
    const std::size_t b = line.find(',', a);
    out.push_back(line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a));
    if (b == std::string_view::npos) break;
    a = b + 1;
  }
  return out;
}

}  // namespace

Toolpath parse_gcode(std::istream& in, const ToolpathOptions& options, std::string_view source) {
  check_options(options);
  GcodeReader r(options, source);
  std::string line;
  while (std::getline(in, line)) r.read_line(line);
  if (in.bad()) throw ToolpathError(std::string(source) + ": read error", 0);
  return r.finish();
}

Toolpath parse_gcode_text(std::string_view text, const ToolpathOptions& options, std::string_view source) {
  std::istringstream in{std::string(text)};
  return parse_gcode(in, options, source);
}

namespace {
std::ifstream open_input(const std::string& path) {
  errno = 0;
  std::ifstream in(path);
  if (!in) throw ToolpathError("cannot open '" + path + "'" + (errno ? std::string(": ") + std::strerror(errno) : ""), 0);
  return in;
}
}  // namespace

Toolpath read_gcode_file(const std::string& path, const ToolpathOptions& options) {
  std::ifstream in = open_input(path);
  return parse_gcode(in, options, path);
}

namespace {

// The CSV reader's position, for its errors.
struct CsvContext {
  std::string source, text;
  int line = 0;
  [[noreturn]] void fail(const std::string& what) const {
    throw ToolpathError(source + ":" + std::to_string(line) + ": " + what + " in '" + text + "'", line);
  }
};

}  // namespace

Toolpath parse_toolpath_csv(std::istream& in, const ToolpathOptions& options, std::string_view source) {
  check_options(options);
  CsvContext cx;
  cx.source = std::string(source);
  std::string line;
  // The header: x,y,z,extrude, then optional columns by name.
  int speed_col = -1, e_col = -1, layer_col = -1, line_col = -1, ncols = 0;
  while (ncols == 0 && std::getline(in, line)) {
    ++cx.line;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    cx.text = line;
    if (trim(line).empty()) continue;
    const auto f = split_commas(line);
    static const char* const kRequired[] = {"x", "y", "z", "extrude"};
    for (std::size_t c = 0; c < 4; ++c)
      if (f.size() <= c || trim(f[c]) != kRequired[c]) cx.fail("the header must start with x,y,z,extrude");
    for (std::size_t c = 4; c < f.size(); ++c) {
      const std::string name = trim(f[c]);
      int* slot = name == "speed"     ? &speed_col
                  : name == "e_per_m" ? &e_col
                  : name == "layer"   ? &layer_col
                  : name == "line"    ? &line_col
                                      : nullptr;
      if (slot == nullptr) cx.fail("unknown column '" + name + "' (optional columns: speed, e_per_m, layer, line)");
      if (*slot >= 0) cx.fail("column '" + name + "' given twice");
      *slot = static_cast<int>(c);
    }
    ncols = static_cast<int>(f.size());
  }
  if (ncols == 0) throw ToolpathError(cx.source + ": no header line (x,y,z,extrude[,speed])", 0);

  PathBuilder b(options, options.layer_z_tolerance_mm / 1000.0);
  std::optional<Vec3> prev;
  std::optional<double> prev_layer;
  std::vector<double> v;
  while (std::getline(in, line)) {
    ++cx.line;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    cx.text = line;
    if (trim(line).empty()) continue;
    const auto f = split_commas(line);
    if (static_cast<int>(f.size()) != ncols)
      cx.fail("expected " + std::to_string(ncols) + " fields, got " + std::to_string(f.size()));
    v.assign(f.size(), 0.0);
    for (std::size_t c = 0; c < f.size(); ++c) {
      const std::optional<double> x = parse_field(f[c]);
      if (!x) cx.fail("field " + std::to_string(c + 1) + " '" + trim(f[c]) + "' is not a number");
      v[c] = *x;
    }
    if (v[3] != 0 && v[3] != 1) cx.fail("extrude must be 0 or 1");
    const double speed = speed_col >= 0 ? v[static_cast<std::size_t>(speed_col)] : 0.0;
    const double e_per_m = e_col >= 0 ? v[static_cast<std::size_t>(e_col)] : 0.0;
    if (speed < 0) cx.fail("speed must be >= 0");
    if (e_per_m < 0) cx.fail("e_per_m must be >= 0");
    if (layer_col >= 0) {
      const double layer = v[static_cast<std::size_t>(layer_col)];
      if (layer != std::floor(layer)) cx.fail("layer must be an integer");
      if (!prev_layer || layer != *prev_layer) b.mark_layer(LayerSource::kCsvColumn);  // the column drives the layers
      prev_layer = layer;
    }
    const Vec3 p(v[0], v[1], v[2]);
    if (prev && (p - *prev).norm() > 0) b.add(*prev, p, v[3] == 1, e_per_m, speed, cx.line);
    prev = p;
  }
  if (in.bad()) throw ToolpathError(cx.source + ": read error", 0);
  Toolpath t = b.finish();
  t.lines = cx.line;
  return t;
}

Toolpath read_toolpath_csv_file(const std::string& path, const ToolpathOptions& options) {
  std::ifstream in = open_input(path);
  return parse_toolpath_csv(in, options, path);
}

const std::vector<std::string>& toolpath_csv_columns() {
  static const std::vector<std::string> kColumns = {"x", "y", "z", "extrude", "speed", "e_per_m", "layer", "line"};
  return kColumns;
}

void write_toolpath_csv(const Toolpath& path, CsvWriter& out) {
  if (path.segments.empty()) return;
  const ToolpathSegment& first = path.segments.front();
  out.row(first.start.x(), first.start.y(), first.start.z(), false, 0.0, 0.0, first.layer, 0);
  Vec3 at = first.start;
  for (const ToolpathSegment& s : path.segments) {
    if (s.start != at) out.row(s.start.x(), s.start.y(), s.start.z(), false, 0.0, 0.0, s.layer, s.line);  // a gap: travel
    out.row(s.end.x(), s.end.y(), s.end.z(), s.extruding, s.speed, s.e_per_m, s.layer, s.line);
    at = s.end;
  }
}

}  // namespace skyforge::sim
