// Checkpoint files (skyforge/config/checkpoint.proto): the sealed envelope, atomic writes,
// rotation of the last K files, and the state of the common pieces (Rng, Adam, normaliser).
//
// A checkpoint is written to a temporary file, fsynced, renamed over the target and the
// directory fsynced, so a crash leaves either the old file or the new one, never half of one.
// Reading checks the envelope (kind, schema version, CRC-32C of the payload) before the
// payload is parsed, and every component's restore checks sizes against the running config:
// a corrupt, foreign or mismatched file is refused with a CheckpointError that says why.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream.h>
#include <google/protobuf/message_lite.h>

#include "skyforge/common/rng.h"
#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/nn/mlp.h"

namespace skyforge {

inline constexpr std::uint32_t kCheckpointSchemaVersion = 3;

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A checkpoint that opens but was written under a config that gives its state another meaning
// (check_resume_config). Not a corruption: an older checkpoint of the same run would not help.
class ConfigMismatch : public CheckpointError {
 public:
  using CheckpointError::CheckpointError;
};

// CRC-32C (Castagnoli), as used by ext4, iSCSI and LevelDB.
std::uint32_t crc32c(std::string_view bytes);

// Envelope bytes of `payload` as a `kind` checkpoint.
std::string seal_checkpoint(std::string_view kind, const google::protobuf::MessageLite& payload);
// Parses sealed bytes into `payload`; `source` names them in errors (usually the path).
void open_checkpoint(std::string_view bytes, std::string_view kind, google::protobuf::MessageLite& payload,
                     const std::string& source);

// CRC-32C continued over more bytes: crc32c(a + b) == crc32c_extend(crc32c(a), b).
std::uint32_t crc32c_extend(std::uint32_t crc, std::string_view bytes);

// Writes a sealed `kind` checkpoint whose payload is too large to hold twice in memory: the
// caller gives the payload's exact size up front, then its bytes in pieces (a protobuf message
// serialised field by field); the file is byte for byte what write_checkpoint would write for
// the same payload (read_checkpoint reads it). Atomic like write_file_atomic: nothing is at
// `path` until commit(); a writer destroyed before commit() removes its temporary file.
// Throws std::runtime_error naming the path on an I/O error, CheckpointError when the pieces do
// not add up to the announced size.
class SealedFileWriter {
 public:
  SealedFileWriter(std::string path, std::string_view kind, std::uint64_t payload_size);
  ~SealedFileWriter();
  SealedFileWriter(const SealedFileWriter&) = delete;
  SealedFileWriter& operator=(const SealedFileWriter&) = delete;
  void write(std::string_view payload_bytes);
  void commit();

 private:
  void put(std::string_view bytes);  // to the file, unchecked
  std::string path_, tmp_;
  int fd_ = -1;
  std::uint64_t size_, written_ = 0;
  std::uint32_t crc_ = 0;
};

// Reads a sealed `kind` checkpoint too large to hold twice, without holding it whole: the
// constructor checks the envelope (kind, schema version) and the payload's CRC-32C in one pass
// over the file, 1 MiB at a time; each payload() call then opens the payload afresh as a
// protobuf input stream limited to it, for the caller to parse piece by piece (a pass each).
// Throws CheckpointError naming the path, as read_checkpoint does.
class SealedFileReader {
 public:
  SealedFileReader(std::string path, std::string_view kind);
  // Calls parse(stream) over the payload; parse returns false for a payload it cannot read.
  template <class Parse>
  void payload(Parse&& parse) const {
    Stream s(*this);
    if (!parse(s.coded()) || !s.coded().ConsumedEntireMessage())
      throw CheckpointError(path_ + ": the " + kind_ + " checkpoint payload does not parse");
  }
  std::uint64_t payload_size() const { return size_; }

 private:
  class Stream {  // the file opened at the payload, limited to it
   public:
    explicit Stream(const SealedFileReader& r);
    ~Stream();
    Stream(const Stream&) = delete;
    Stream& operator=(const Stream&) = delete;
    google::protobuf::io::CodedInputStream& coded() { return *coded_; }

   private:
    int fd_ = -1;
    std::unique_ptr<google::protobuf::io::ZeroCopyInputStream> file_;
    std::unique_ptr<google::protobuf::io::CodedInputStream> coded_;
  };
  std::string path_, kind_;
  std::uint64_t offset_ = 0, size_ = 0;
};

// Protobuf wire-format pieces for such payloads: a varint, and a length-delimited field's key
// and length (what precedes `length` bytes of field `field`).
void append_varint(std::string& out, std::uint64_t v);
std::string length_delimited_key(int field, std::uint64_t length);
std::size_t varint_size(std::uint64_t v);

// Writes `bytes` to `path` atomically (tmp + fsync + rename + directory fsync). Throws
// std::runtime_error naming the path and the system error.
void write_file_atomic(const std::string& path, std::string_view bytes);
std::string read_file(const std::string& path);

void write_checkpoint(const std::string& path, std::string_view kind, const google::protobuf::MessageLite& payload);
void read_checkpoint(const std::string& path, std::string_view kind, google::protobuf::MessageLite& payload);

// Numbered checkpoints <dir>/<prefix><number>.ckpt: the newest `keep` survive each add.
class CheckpointRotation {
 public:
  CheckpointRotation(std::filesystem::path dir, std::string prefix, std::size_t keep);
  // Path for checkpoint `number` (not yet written).
  std::string path(std::uint64_t number) const;
  // Deletes all but the newest `keep` (call after writing one).
  void prune() const;
  // Existing checkpoints, oldest first.
  std::vector<std::pair<std::uint64_t, std::string>> list() const;
  std::optional<std::string> latest() const;

 private:
  std::filesystem::path dir_;
  std::string prefix_;
  std::size_t keep_;
};

// The checkpoint that `--resume PATH` means: PATH itself if it is a file, else the newest
// <prefix><n>.ckpt in PATH/checkpoints or PATH. Throws CheckpointError when there is none.
std::string resolve_resume_path(const std::string& path, const std::string& prefix);

// Reads the `kind` checkpoint that `--resume PATH` means into `payload` and returns its path.
// PATH a file: that file, or a CheckpointError. PATH a directory: its newest <prefix><n>.ckpt
// that opens (envelope, CRC-32C, payload); each newer one that does not is reported as a
// warning and the one before it tried, so a crash that corrupted the newest file costs one
// checkpoint period, not the run. Throws CheckpointError when none opens (naming each reason).
std::string read_resume_checkpoint(const std::string& path, const std::string& prefix, std::string_view kind,
                                   google::protobuf::MessageLite& payload);

// Refuses to resume a run under a config that changes what the state means: every setting
// must match the checkpoint's except the ones that only say how long or how loudly to run
// (trainer.total_steps, max_wall_time_s, progress/metrics/eval/checkpoint intervals, run_dir,
// stop_at_success; distributed timing). The ConfigMismatch names the first differing field.
void check_resume_config(const config::Experiment& saved, const config::Experiment& now);

// Common component states.
config::RngState save_rng(const Rng& rng);
Rng load_rng(const config::RngState& s, const std::string& what);
config::AdamState save_adam(const nn::Adam& opt);
void load_adam(const config::AdamState& s, nn::Adam& opt, const std::string& what);
config::NormalizerState save_normalizer(const nn::RunningNormalizer& n);
void load_normalizer(const config::NormalizerState& s, nn::RunningNormalizer& n, const std::string& what);
// Copies `src` into `dst`, which must have the same size (names `what` otherwise).
void load_floats(const google::protobuf::RepeatedField<float>& src, std::span<float> dst, const std::string& what);

}  // namespace skyforge
