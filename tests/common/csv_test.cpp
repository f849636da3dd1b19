// The one CSV writer: header and rows, one number format (shortest round trip), quoting, append
// mode, and write errors reported as errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "skyforge/common/csv.h"

namespace skyforge {
namespace {

std::string field(auto v) {
  std::string s;
  append_csv_field(s, v);
  return s;
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct TempDir {
  std::filesystem::path path = std::filesystem::temp_directory_path() / ("skyforge_csv_" + std::to_string(::getpid()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
};

TEST(Csv, NumbersHaveOneFormat) {
  EXPECT_EQ(field(0), "0");
  EXPECT_EQ(field(-42), "-42");
  EXPECT_EQ(field(std::uint64_t{18446744073709551615u}), "18446744073709551615");
  EXPECT_EQ(field(std::size_t{7}), "7");
  EXPECT_EQ(field(true), "1");
  EXPECT_EQ(field(false), "0");
  EXPECT_EQ(field(0.0), "0");
  EXPECT_EQ(field(1.0), "1");
  EXPECT_EQ(field(0.1), "0.1");
  EXPECT_EQ(field(-2.5), "-2.5");
  EXPECT_EQ(field(100000.0), "100000");  // fixed notation up to 1e16, as Python's repr()
  EXPECT_EQ(field(123456.789), "123456.789");
  EXPECT_EQ(field(0.0001), "0.0001");
  EXPECT_EQ(field(0.00001234), "1.234e-05");
  EXPECT_EQ(field(1e16), "1e+16");
  EXPECT_EQ(field(0.1 + 0.2), "0.30000000000000004");  // every digit the value needs
  EXPECT_EQ(field(0.1f), "0.1");                       // a float as a float
  EXPECT_EQ(field(-0.8038f), "-0.8038");
  EXPECT_EQ(field(std::nan("")), "nan");
  EXPECT_EQ(field(-std::numeric_limits<double>::quiet_NaN()), "nan");
  EXPECT_EQ(field(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(field(-std::numeric_limits<float>::infinity()), "-inf");
}

TEST(Csv, DoublesReadBackExactly) {
  for (double v : {1.0 / 3, -2.0 / 7, 6.02214076e23, 1.602176634e-19, 9.999999999999999e15, 0.0001, 0.00009999,
                   std::numeric_limits<double>::max(), std::numeric_limits<double>::denorm_min()}) {
    const std::string s = field(v);
    EXPECT_EQ(std::strtod(s.c_str(), nullptr), v) << s;
  }
}

TEST(Csv, TextIsQuotedOnlyWhenItMustBe) {
  EXPECT_EQ(field("success"), "success");
  EXPECT_EQ(field(std::string("two words")), "two words");
  EXPECT_EQ(field("a,b"), "\"a,b\"");
  EXPECT_EQ(field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(field("line\nbreak"), "\"line\nbreak\"");
  EXPECT_EQ(field("cr\r"), "\"cr\r\"");
  EXPECT_EQ(field(""), "");
  EXPECT_EQ(csv_line({"t_s", "name,with comma", "x"}), "t_s,\"name,with comma\",x");
}

TEST(Csv, WritesHeaderAndRows) {
  TempDir d;
  const auto p = d.path / "a.csv";
  CsvWriter w(p.string(), {"episode", "t", "end", "ok"});
  w.row(0, 0.01, "success", true);
  w.field(1).field(2.5f).field("time,limit").field(false);
  w.end_row();
  w.close();
  EXPECT_EQ(read_text(p), "episode,t,end,ok\n0,0.01,success,1\n1,2.5,\"time,limit\",0\n");
  EXPECT_EQ(w.name(), p.string());
  EXPECT_EQ(w.columns().size(), 4u);
}

TEST(Csv, RowOfTheWrongWidthIsRefusedAndNothingIsWritten) {
  TempDir d;
  const auto p = d.path / "w.csv";
  CsvWriter w(p.string(), {"a", "b"});
  EXPECT_THROW(w.row(1), std::logic_error);
  EXPECT_THROW(w.row(1, 2, 3), std::logic_error);
  w.row(4, 5);  // still usable: the refused rows left nothing behind
  w.close();
  EXPECT_EQ(read_text(p), "a,b\n4,5\n");
}

TEST(Csv, AppendModeAddsRowsWithoutAHeader) {
  TempDir d;
  const auto p = d.path / "r.csv";
  {
    CsvWriter w(p.string(), {"a", "b"});
    w.row(1, 2);
    w.close();
  }
  CsvWriter w(p.string(), {"a", "b"}, CsvWriter::Mode::kAppend);
  w.row(3, 4);
  w.flush();
  EXPECT_EQ(read_text(p), "a,b\n1,2\n3,4\n");
  // A new file truncates.
  CsvWriter fresh(p.string(), {"c"});
  fresh.close();
  EXPECT_EQ(read_text(p), "c\n");
}

TEST(Csv, WritesToAStream) {
  std::ostringstream out;
  CsvWriter w(out, "memory", {"x", "y"});
  w.row(1.5, -3);
  w.close();
  EXPECT_EQ(out.str(), "x,y\n1.5,-3\n");
}

TEST(Csv, WriteErrorsAreErrors) {
  // A file that cannot be created names the path.
  try {
    CsvWriter w("/nonexistent_dir_skyforge/x.csv", {"a"});
    FAIL() << "no error";
  } catch (const CsvError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir_skyforge/x.csv"), std::string::npos) << e.what();
  }
  // A full device: the rows sit in the buffer; flushing or closing reports the failure.
  if (std::filesystem::exists("/dev/full")) {
    CsvWriter w("/dev/full", {"a", "b"});
    w.row(1, 2);
    EXPECT_THROW(w.flush(), CsvError);
    CsvWriter c("/dev/full", {"a"});
    for (int i = 0; i < 10; ++i) c.row(i);
    EXPECT_THROW(c.close(), CsvError);
  }
  // A stream that has failed.
  std::ostringstream bad;
  bad.setstate(std::ios::badbit);
  EXPECT_THROW(CsvWriter(bad, "bad stream", {"a"}), CsvError);
}

TEST(Csv, WriterMoves) {
  TempDir d;
  const auto p = d.path / "m.csv";
  CsvWriter a(p.string(), {"a"});
  CsvWriter b = std::move(a);
  b.row(7);
  b.close();
  EXPECT_EQ(read_text(p), "a\n7\n");
}

}  // namespace
}  // namespace skyforge
