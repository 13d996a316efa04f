// Writing result files so that nothing already written is lost: content goes to a temporary file
// beside the target and replaces it by rename(2) only once complete. A failure or crash midway
// leaves any earlier file at the target path untouched.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

namespace expcap {

class AtomicFileWriter {
 public:
  // Opens a temporary file next to `target`. Throws Error if the folder is not writable.
  explicit AtomicFileWriter(std::filesystem::path target);
  ~AtomicFileWriter();  // Removes the temporary file unless Commit() succeeded.
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  std::ostream& stream() { return out_; }
  // Flushes, closes and renames onto the target. Throws Error on any I/O failure.
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  std::ofstream out_;
  bool committed_ = false;
};

// Convenience: atomically replaces `target` with `content`.
void WriteFileAtomically(const std::filesystem::path& target, const std::string& content);

// Path for a temporary sibling of `target` (same folder, so rename is atomic), unique per process.
std::filesystem::path TemporarySiblingPath(const std::filesystem::path& target);

}  // namespace expcap
