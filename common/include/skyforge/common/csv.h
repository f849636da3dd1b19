// The one CSV writer (RFC 4180) of every tool: a header line of column names, then rows of one
// field per column, lines ending in LF.
//
// Fields, the same in every file:
//   - integers in decimal; bools as 1 and 0;
//   - floating point as the shortest text that reads back to the same value of its own type
//     (std::to_chars: a float as a float, a double as a double), in fixed notation for
//     magnitudes in [1e-4, 1e16) and zero, scientific otherwise (the rule of Python's repr());
//     NaN as nan, infinities as inf and -inf (what Python's float() and numpy read);
//   - text as is, or quoted ("...", a quote doubled) when it holds a comma, a quote, CR or LF.
//
// Write errors are errors: opening, every row, flush() and close() throw CsvError naming the
// file when the stream failed. The destructor closes without reporting: call close() to know
// that everything reached the file.
#pragma once

#include <charconv>
#include <cstddef>
#include <fstream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace skyforge {

class CsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One field's text, appended to `line` (no separator).
void append_csv_field(std::string& line, double v);
void append_csv_field(std::string& line, float v);
void append_csv_field(std::string& line, std::string_view text);
inline void append_csv_field(std::string& line, const char* text) { append_csv_field(line, std::string_view(text)); }
inline void append_csv_field(std::string& line, const std::string& text) {
  append_csv_field(line, std::string_view(text));
}
template <class T>
  requires std::is_integral_v<T>
void append_csv_field(std::string& line, T v) {
  if constexpr (std::is_same_v<T, bool>) {
    line += v ? '1' : '0';
  } else {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    line.append(buf, r.ptr);
  }
}

// A line of fields separated by commas (the header line, without the LF).
std::string csv_line(const std::vector<std::string>& fields);

class CsvWriter {
 public:
  enum class Mode {
    kCreate,  // create or truncate the file and write the header
    kAppend,  // append rows to a file that already starts with this header (none written)
  };
  CsvWriter(const std::string& path, std::vector<std::string> columns, Mode mode = Mode::kCreate);
  // Header and rows into `out` (stdout, a string stream), which must outlive the writer;
  // `name` names it in errors.
  CsvWriter(std::ostream& out, std::string name, std::vector<std::string> columns);
  ~CsvWriter();
  CsvWriter(CsvWriter&&) noexcept;
  CsvWriter& operator=(CsvWriter&&) noexcept;
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // One row, one argument per column (std::logic_error on another count).
  template <class... T>
  void row(const T&... fields) {
    (field(fields), ...);
    end_row();
  }
  // The same one field at a time (for field lists walked at run time): field() per column,
  // then end_row().
  template <class T>
  CsvWriter& field(const T& v) {
    if (fields_++ > 0) line_ += ',';
    append_csv_field(line_, v);
    return *this;
  }
  void end_row();

  void flush();  // pushes the rows to the file (or stream)
  void close();  // flush and close the file; for a stream, flush
  const std::string& name() const { return name_; }
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  std::ostream& out() { return external_ ? *external_ : file_; }
  void check(const char* what);

  std::ofstream file_;
  std::ostream* external_ = nullptr;
  std::string name_;
  std::vector<std::string> columns_;
  std::string line_;
  std::size_t fields_ = 0;
};

}  // namespace skyforge
