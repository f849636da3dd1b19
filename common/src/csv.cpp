#include "skyforge/common/csv.h"

#include <cerrno>
#include <cmath>
#include <cstring>

namespace skyforge {
namespace {

template <class F>
void append_float(std::string& line, F v) {
  if (std::isnan(v)) {
    line += "nan";
    return;
  }
  if (std::isinf(v)) {
    line += v > 0 ? "inf" : "-inf";
    return;
  }
  const F a = std::fabs(v);
  const bool fixed = a == 0 || (a >= F(1e-4) && a < F(1e16));
  char buf[64];  // the longest: 17 significant digits after "-0.000"
  const auto format = fixed ? std::chars_format::fixed : std::chars_format::scientific;
  const auto r = std::to_chars(buf, buf + sizeof buf, v, format);
  line.append(buf, r.ptr);
}

// What failed, and errno's reason when the failing call set one (errno is cleared before each
// stream operation that is checked).
std::string failure(const std::string& what, const std::string& name) {
  const int e = errno;
  return "cannot " + what + " " + name + (e != 0 ? std::string(": ") + std::strerror(e) : std::string());
}

}  // namespace

void append_csv_field(std::string& line, double v) { append_float(line, v); }
void append_csv_field(std::string& line, float v) { append_float(line, v); }

void append_csv_field(std::string& line, std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) {
    line += text;
    return;
  }
  line += '"';
  for (char c : text) {
    if (c == '"') line += '"';
    line += c;
  }
  line += '"';
}

std::string csv_line(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) line += ',';
    append_csv_field(line, fields[i]);
  }
  return line;
}

CsvWriter::CsvWriter(const std::string& path, std::vector<std::string> columns, Mode mode)
    : name_(path), columns_(std::move(columns)) {
  errno = 0;
  file_.open(path, mode == Mode::kAppend ? std::ios::app : std::ios::trunc | std::ios::out);
  if (!file_) throw CsvError(failure("write", path));
  if (mode == Mode::kCreate) {
    errno = 0;
    file_ << csv_line(columns_) << '\n';
    check("write");
  }
}

CsvWriter::CsvWriter(std::ostream& out, std::string name, std::vector<std::string> columns)
    : external_(&out), name_(std::move(name)), columns_(std::move(columns)) {
  errno = 0;
  out << csv_line(columns_) << '\n';
  check("write");
}

CsvWriter::~CsvWriter() = default;
CsvWriter::CsvWriter(CsvWriter&&) noexcept = default;
CsvWriter& CsvWriter::operator=(CsvWriter&&) noexcept = default;

void CsvWriter::end_row() {
  const std::size_t n = fields_;
  fields_ = 0;
  if (n != columns_.size()) {
    line_.clear();
    throw std::logic_error("CSV row of " + std::to_string(n) + " fields for the " + std::to_string(columns_.size()) +
                           " columns of " + name_);
  }
  line_ += '\n';
  errno = 0;
  out() << line_;
  line_.clear();
  check("write");
}

void CsvWriter::flush() {
  errno = 0;
  out().flush();
  check("flush");
}

void CsvWriter::close() {
  if (external_) {
    flush();
    return;
  }
  if (!file_.is_open()) return;
  errno = 0;
  file_.close();
  check("close");
}

void CsvWriter::check(const char* what) {
  if (!out()) throw CsvError(failure(what, name_));
}

}  // namespace skyforge
