#include "skyforge/common/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <optional>
#include <limits>

#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/util/message_differencer.h>
#include <google/protobuf/wire_format_lite.h>
#include <spdlog/spdlog.h>

namespace skyforge {
namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : c >> 1;  // reflected Castagnoli
    t[i] = c;
  }
  return t;
}
constexpr auto kCrcTable = make_crc_table();

std::string errno_text() { return std::strerror(errno); }

void fsync_dir(const std::filesystem::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // best effort: the rename itself is atomic
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::uint32_t crc32c(std::string_view bytes) { return crc32c_extend(0, bytes); }

std::uint32_t crc32c_extend(std::uint32_t crc, std::string_view bytes) {
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  std::size_t i = 0;
#if defined(__SSE4_2__)
  // The SSE4.2 crc32 instruction computes exactly this polynomial, 8 bytes at a time.
  std::uint64_t c64 = c;
  for (; i + 8 <= bytes.size(); i += 8) {
    std::uint64_t w;
    std::memcpy(&w, bytes.data() + i, 8);
    c64 = __builtin_ia32_crc32di(c64, w);
  }
  c = static_cast<std::uint32_t>(c64);
#endif
  for (; i < bytes.size(); ++i) c = kCrcTable[(c ^ static_cast<unsigned char>(bytes[i])) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string seal_checkpoint(std::string_view kind, const google::protobuf::MessageLite& payload) {
  config::CheckpointFile f;
  f.set_kind(std::string(kind));
  f.set_schema_version(kCheckpointSchemaVersion);
  if (!payload.SerializeToString(f.mutable_payload()))
    throw CheckpointError("cannot serialise the " + std::string(kind) + " checkpoint");
  f.set_crc32c(crc32c(f.payload()));
  std::string out;
  if (!f.SerializeToString(&out)) throw CheckpointError("cannot serialise the checkpoint envelope");
  return out;
}

void open_checkpoint(std::string_view bytes, std::string_view kind, google::protobuf::MessageLite& payload,
                     const std::string& source) {
  config::CheckpointFile f;
  if (bytes.empty()) throw CheckpointError(source + ": empty file, not a checkpoint");
  if (!f.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())) || !f.has_kind() || !f.has_payload() ||
      !f.has_crc32c())
    throw CheckpointError(source + ": not a Skyforge checkpoint (unreadable envelope: truncated or another format)");
  if (f.kind() != kind)
    throw CheckpointError(source + ": a '" + f.kind() + "' checkpoint, expected a '" + std::string(kind) + "' one");
  if (f.schema_version() != kCheckpointSchemaVersion)
    throw CheckpointError(source + ": checkpoint schema version " + std::to_string(f.schema_version()) +
                          ", this build reads version " + std::to_string(kCheckpointSchemaVersion));
  const std::uint32_t crc = crc32c(f.payload());
  if (crc != f.crc32c())
    throw CheckpointError(source + ": checksum mismatch (the file is corrupt): CRC-32C " + std::to_string(crc) +
                          ", recorded " + std::to_string(f.crc32c()));
  if (!payload.ParseFromString(f.payload()))
    throw CheckpointError(source + ": the " + std::string(kind) + " checkpoint payload does not parse");
}

void append_varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}

std::size_t varint_size(std::uint64_t v) {
  std::size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}

std::string length_delimited_key(int field, std::uint64_t length) {
  std::string out;
  append_varint(out, (static_cast<std::uint64_t>(field) << 3) | 2u);
  append_varint(out, length);
  return out;
}

// The envelope (CheckpointFile) in field order, as protobuf serialises it: kind (1),
// schema_version (2), the payload's key and length (3), the payload, the CRC-32C (4, fixed32).
SealedFileWriter::SealedFileWriter(std::string path, std::string_view kind, std::uint64_t payload_size)
    : path_(std::move(path)), tmp_(path_ + ".tmp"), size_(payload_size) {
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("cannot write '" + tmp_ + "': " + errno_text());
  std::string head = length_delimited_key(1, kind.size());
  head += kind;
  head.push_back(static_cast<char>((2 << 3) | 0));
  append_varint(head, kCheckpointSchemaVersion);
  head += length_delimited_key(3, payload_size);
  put(head);
}

SealedFileWriter::~SealedFileWriter() {
  if (fd_ < 0) return;
  ::close(fd_);
  ::unlink(tmp_.c_str());
}

void SealedFileWriter::put(std::string_view bytes) {
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t w = ::write(fd_, bytes.data() + off, bytes.size() - off);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) throw std::runtime_error("cannot write '" + tmp_ + "': " + errno_text());
    off += static_cast<std::size_t>(w);
  }
}

void SealedFileWriter::write(std::string_view payload_bytes) {
  if (written_ + payload_bytes.size() > size_)
    throw CheckpointError(path_ + ": the payload is longer than the " + std::to_string(size_) + " bytes announced");
  crc_ = crc32c_extend(crc_, payload_bytes);
  written_ += payload_bytes.size();
  put(payload_bytes);
}

void SealedFileWriter::commit() {
  if (written_ != size_)
    throw CheckpointError(path_ + ": " + std::to_string(written_) + " payload bytes written, " +
                          std::to_string(size_) + " announced");
  char tail[5] = {static_cast<char>((4 << 3) | 5)};
  for (int k = 0; k < 4; ++k) tail[1 + k] = static_cast<char>((crc_ >> (8 * k)) & 0xFFu);
  put(std::string_view(tail, 5));
  if (::fsync(fd_) != 0) throw std::runtime_error("cannot flush '" + tmp_ + "': " + errno_text());
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    ::unlink(tmp_.c_str());
    throw std::runtime_error("cannot close '" + tmp_ + "': " + errno_text());
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    ::unlink(tmp_.c_str());
    throw std::runtime_error("cannot rename '" + tmp_ + "' to '" + path_ + "': " + errno_text());
  }
  fsync_dir(std::filesystem::path(path_).parent_path());
}

namespace {
using google::protobuf::io::CodedInputStream;
using google::protobuf::io::FileInputStream;
constexpr int kReadBlock = 1 << 20;

int open_for_reading(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw CheckpointError("cannot open '" + path + "': " + errno_text());
  return fd;
}
}  // namespace

// One pass: kind (1), schema_version (2), the payload (3) read through for its CRC-32C, the
// recorded CRC (4); fields in any order, unknown ones skipped, as protobuf would parse them.
SealedFileReader::SealedFileReader(std::string path, std::string_view kind) : path_(std::move(path)), kind_(kind) {
  const int fd = open_for_reading(path_);
  std::optional<std::string> got_kind;
  std::optional<std::uint32_t> version, recorded;
  std::optional<std::uint32_t> crc;
  {
    FileInputStream file(fd, kReadBlock);
    CodedInputStream in(&file);
    in.SetTotalBytesLimit(std::numeric_limits<int>::max());
    std::string block;
    bool ok = true;
    for (std::uint32_t tag; ok && (tag = in.ReadTag()) != 0;) {
      std::uint32_t v = 0;
      switch (tag) {
        case (1 << 3) | 2:
          got_kind.emplace();
          ok = in.ReadVarint32(&v) && v <= 256 && in.ReadString(&*got_kind, static_cast<int>(v));
          break;
        case (2 << 3) | 0: ok = in.ReadVarint32(&v); version = v; break;
        case (4 << 3) | 5: ok = in.ReadLittleEndian32(&v); recorded = v; break;
        case (3 << 3) | 2: {
          ok = in.ReadVarint32(&v);
          offset_ = static_cast<std::uint64_t>(in.CurrentPosition());
          size_ = v;
          std::uint32_t c = 0;
          for (std::uint64_t left = size_; ok && left > 0;) {
            const int n = static_cast<int>(std::min<std::uint64_t>(left, kReadBlock));
            block.resize(static_cast<std::size_t>(n));
            ok = in.ReadRaw(block.data(), n);
            c = crc32c_extend(c, block);
            left -= static_cast<std::uint64_t>(n);
          }
          crc = c;
          break;
        }
        default: ok = google::protobuf::internal::WireFormatLite::SkipField(&in, tag);
      }
    }
    ::close(fd);
    if (!ok || !got_kind || !crc || !recorded)
      throw CheckpointError(path_ + ": not a Skyforge checkpoint (unreadable envelope: truncated or another format)");
  }
  if (*got_kind != kind)
    throw CheckpointError(path_ + ": a '" + *got_kind + "' checkpoint, expected a '" + kind_ + "' one");
  if (version.value_or(0) != kCheckpointSchemaVersion)
    throw CheckpointError(path_ + ": checkpoint schema version " + std::to_string(version.value_or(0)) +
                          ", this build reads version " + std::to_string(kCheckpointSchemaVersion));
  if (*crc != *recorded)
    throw CheckpointError(path_ + ": checksum mismatch (the file is corrupt): CRC-32C " + std::to_string(*crc) +
                          ", recorded " + std::to_string(*recorded));
}

SealedFileReader::Stream::Stream(const SealedFileReader& r) : fd_(open_for_reading(r.path_)) {
  file_ = std::make_unique<FileInputStream>(fd_, kReadBlock);
  if (!file_->Skip(static_cast<int>(r.offset_))) throw CheckpointError(r.path_ + ": shorter than its envelope says");
  coded_ = std::make_unique<CodedInputStream>(file_.get());
  coded_->SetTotalBytesLimit(std::numeric_limits<int>::max());
  coded_->PushLimit(static_cast<int>(r.size_));
}

SealedFileReader::Stream::~Stream() {
  coded_.reset();
  file_.reset();
  ::close(fd_);
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write '" + tmp + "': " + errno_text());
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      const std::string err = errno_text();
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error("cannot write '" + tmp + "': " + err);
    }
    off += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const std::string err = errno_text();
    ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot flush '" + tmp + "': " + err);
  }
  if (::close(fd) != 0) throw std::runtime_error("cannot close '" + tmp + "': " + errno_text());
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "': " + errno_text());
  fsync_dir(std::filesystem::path(path).parent_path());
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw std::runtime_error("cannot read '" + path + "'");
  return ss.str();
}

void write_checkpoint(const std::string& path, std::string_view kind, const google::protobuf::MessageLite& payload) {
  write_file_atomic(path, seal_checkpoint(kind, payload));
}

void read_checkpoint(const std::string& path, std::string_view kind, google::protobuf::MessageLite& payload) {
  std::string bytes;
  try {
    bytes = read_file(path);
  } catch (const std::runtime_error& e) {
    throw CheckpointError(e.what());
  }
  open_checkpoint(bytes, kind, payload, path);
}

CheckpointRotation::CheckpointRotation(std::filesystem::path dir, std::string prefix, std::size_t keep)
    : dir_(std::move(dir)), prefix_(std::move(prefix)), keep_(std::max<std::size_t>(1, keep)) {}

std::string CheckpointRotation::path(std::uint64_t number) const {
  return (dir_ / (prefix_ + std::to_string(number) + ".ckpt")).string();
}

std::vector<std::pair<std::uint64_t, std::string>> CheckpointRotation::list() const {
  std::vector<std::pair<std::uint64_t, std::string>> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= prefix_.size() + 5 || name.compare(0, prefix_.size(), prefix_) != 0 ||
        name.compare(name.size() - 5, 5, ".ckpt") != 0)
      continue;
    const std::string num = name.substr(prefix_.size(), name.size() - prefix_.size() - 5);
    if (num.empty() || num.size() > 19 || !std::all_of(num.begin(), num.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    out.emplace_back(std::stoull(num), e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void CheckpointRotation::prune() const {
  auto all = list();
  if (all.size() <= keep_) return;
  for (std::size_t i = 0; i + keep_ < all.size(); ++i) {
    std::error_code ec;
    std::filesystem::remove(all[i].second, ec);
  }
}

std::optional<std::string> CheckpointRotation::latest() const {
  auto all = list();
  if (all.empty()) return std::nullopt;
  return all.back().second;
}

std::string resolve_resume_path(const std::string& path, const std::string& prefix) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) return path;
  if (!std::filesystem::is_directory(path, ec))
    throw CheckpointError("--resume " + path + ": no such checkpoint file or run directory");
  for (const auto& dir : {std::filesystem::path(path) / "checkpoints", std::filesystem::path(path)})
    if (auto latest = CheckpointRotation(dir, prefix, 1).latest()) return *latest;
  throw CheckpointError("--resume " + path + ": no " + prefix + "<n>.ckpt checkpoint in it or in its checkpoints/");
}

std::string read_resume_checkpoint(const std::string& path, const std::string& prefix, std::string_view kind,
                                   google::protobuf::MessageLite& payload) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) {
    read_checkpoint(path, kind, payload);
    return path;
  }
  resolve_resume_path(path, prefix);  // the errors for no directory and no checkpoint in it
  std::vector<std::pair<std::uint64_t, std::string>> all;
  for (const auto& dir : {std::filesystem::path(path) / "checkpoints", std::filesystem::path(path)}) {
    all = CheckpointRotation(dir, prefix, 1).list();
    if (!all.empty()) break;
  }
  std::string reasons;
  for (auto it = all.rbegin(); it != all.rend(); ++it) {
    try {
      read_checkpoint(it->second, kind, payload);
      return it->second;
    } catch (const CheckpointError& e) {
      spdlog::warn("--resume: {} is not usable ({}); trying the checkpoint before it", it->second, e.what());
      reasons += std::string(reasons.empty() ? "" : "; ") + e.what();
    }
  }
  throw CheckpointError("--resume " + path + ": no usable " + prefix + "<n>.ckpt checkpoint (" + reasons + ")");
}

void check_resume_config(const config::Experiment& saved, const config::Experiment& now) {
  auto strip = [](config::Experiment c) {
    auto* t = c.mutable_trainer();
    for (auto* f : {"total_steps", "max_wall_time_s", "progress_interval_s", "metrics_interval_steps",
                    "eval_interval_steps", "eval_episodes", "eval_stage", "checkpoint_interval_steps", "run_dir",
                    "stop_at_success", "keep_checkpoints", "checkpoint_replay"}) {
      const auto* fd = t->GetDescriptor()->FindFieldByName(f);
      if (fd) t->GetReflection()->ClearField(t, fd);
    }
    auto* d = c.mutable_distributed();
    for (auto* f : {"stats_period_s", "replay_snapshot_period_s", "learner_checkpoint_period_s", "on_learner_loss",
                    "liveness_timeout_s", "replay_timeout_s", "num_actors"}) {
      const auto* fd = d->GetDescriptor()->FindFieldByName(f);
      if (fd) d->GetReflection()->ClearField(d, fd);
    }
    return c;
  };
  const config::Experiment a = strip(saved), b = strip(now);
  google::protobuf::util::MessageDifferencer diff;
  std::string report;
  diff.ReportDifferencesToString(&report);
  if (!diff.Compare(a, b)) {
    const std::string first = report.substr(0, report.find('\n'));
    throw ConfigMismatch("the checkpoint was written under a different config; resuming would change what its state "
                          "means (" + first + "); resume with the checkpoint's own config (the run's config.pbtxt)");
  }
}

config::RngState save_rng(const Rng& rng) {
  const Rng::State st = rng.state();
  config::RngState out;
  for (std::uint64_t w : st.s) out.add_s(w);
  out.set_spare(st.spare);
  out.set_spare_valid(st.has_spare);
  return out;
}

Rng load_rng(const config::RngState& s, const std::string& what) {
  if (s.s_size() != 4) throw CheckpointError(what + ": RNG state has " + std::to_string(s.s_size()) + " words, expected 4");
  Rng::State st;
  for (int i = 0; i < 4; ++i) st.s[i] = s.s(i);
  if (st.s[0] == 0 && st.s[1] == 0 && st.s[2] == 0 && st.s[3] == 0) throw CheckpointError(what + ": RNG state is all zero");
  st.spare = s.spare();
  st.has_spare = s.spare_valid();
  Rng r;
  r.set_state(st);
  return r;
}

config::AdamState save_adam(const nn::Adam& opt) {
  config::AdamState s;
  s.set_t(opt.steps());
  s.mutable_m()->Add(opt.m().begin(), opt.m().end());
  s.mutable_v()->Add(opt.v().begin(), opt.v().end());
  return s;
}

void load_adam(const config::AdamState& s, nn::Adam& opt, const std::string& what) {
  if (static_cast<std::size_t>(s.m_size()) != opt.m().size() || static_cast<std::size_t>(s.v_size()) != opt.v().size())
    throw CheckpointError(what + ": optimizer state has " + std::to_string(s.m_size()) + " moments, the network has " +
                          std::to_string(opt.m().size()) + " parameters");
  opt.restore({s.m().data(), static_cast<std::size_t>(s.m_size())}, {s.v().data(), static_cast<std::size_t>(s.v_size())},
              s.t());
}

config::NormalizerState save_normalizer(const nn::RunningNormalizer& n) {
  config::NormalizerState s;
  s.set_count(n.count());
  s.mutable_mean()->Add(n.mean().begin(), n.mean().end());
  s.mutable_m2()->Add(n.m2().begin(), n.m2().end());
  return s;
}

void load_normalizer(const config::NormalizerState& s, nn::RunningNormalizer& n, const std::string& what) {
  if (static_cast<std::size_t>(s.mean_size()) != n.dim() || static_cast<std::size_t>(s.m2_size()) != n.dim())
    throw CheckpointError(what + ": normaliser of dimension " + std::to_string(s.mean_size()) + ", expected " +
                          std::to_string(n.dim()));
  try {
    n.restore({s.mean().data(), n.dim()}, {s.m2().data(), n.dim()}, s.count());
  } catch (const std::exception& e) {
    throw CheckpointError(what + ": " + e.what());
  }
}

void load_floats(const google::protobuf::RepeatedField<float>& src, std::span<float> dst, const std::string& what) {
  if (static_cast<std::size_t>(src.size()) != dst.size())
    throw CheckpointError(what + ": " + std::to_string(src.size()) + " values, expected " + std::to_string(dst.size()));
  std::copy(src.begin(), src.end(), dst.begin());
}

}  // namespace skyforge
