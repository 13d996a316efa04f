#include "expcap/base/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <system_error>

#include "expcap/base/error.h"

namespace expcap {

std::filesystem::path TemporarySiblingPath(const std::filesystem::path& target) {
  static std::atomic<int> counter{0};
  std::filesystem::path dir = target.parent_path();
  std::string name = "." + target.filename().string() + ".tmp." + std::to_string(::getpid()) +
                     "." + std::to_string(counter++);
  return dir.empty() ? std::filesystem::path(name) : dir / name;
}

AtomicFileWriter::AtomicFileWriter(std::filesystem::path target)
    : target_(std::move(target)), temp_(TemporarySiblingPath(target_)) {
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    throw Error("cannot write " + target_.string() + ": folder missing or not writable");
  }
}

AtomicFileWriter::~AtomicFileWriter() {
  if (!committed_) {
    out_.close();
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
}

void AtomicFileWriter::Commit() {
  out_.flush();
  bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok) throw Error("cannot write " + target_.string() + ": write failed (disk full?)");
  std::error_code ec;
  std::filesystem::rename(temp_, target_, ec);
  if (ec) throw Error("cannot write " + target_.string() + ": " + ec.message());
  committed_ = true;
}

void WriteFileAtomically(const std::filesystem::path& target, const std::string& content) {
  AtomicFileWriter writer(target);
  writer.stream() << content;
  writer.Commit();
}

}  // namespace expcap
