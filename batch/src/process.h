// Private to batch/: running one step of an item as a child process (the expcap program itself).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace expcap::batch {

struct ProcessResult {
  int exit_code = -1;  // the child's exit status; -1 when it was killed by a signal
  int signal = 0;      // the signal that killed it, 0 if it exited
  bool ok() const { return exit_code == 0; }
};

// Runs argv[0] (a path, not searched in PATH) with `argv`, its stdout written to `stdout_path`
// (truncated; empty: appended to `stderr_path` too) and its stderr appended to `stderr_path`;
// stdin is /dev/null. Waits for it. The child gets SIGTERM when
// the thread that started it dies (PR_SET_PDEATHSIG), so killing a batch stops its steps too
// instead of leaving them to add to the library behind a restarted batch. Throws expcap::Error
// when the child cannot be started.
ProcessResult RunProcess(const std::vector<std::string>& argv,
                         const std::filesystem::path& stdout_path,
                         const std::filesystem::path& stderr_path);

}  // namespace expcap::batch
