// Private to batch/: the worker processes that run a batch's items (batch/README.md, "Why worker
// processes"), and running one command of the expcap program inside such a worker.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace expcap::batch {

struct ProcessResult {
  int exit_code = -1;  // the child's exit status; -1 when it was killed by a signal
  int signal = 0;      // the signal that killed it, 0 if it exited
  bool ok() const { return exit_code == 0; }
};

// A child process (argv[0] a path, not searched in PATH) that talks to its parent over one Unix
// stream socket, which is the child's stdin; its stdout is /dev/null, its stderr the parent's.
// Lines of text go both ways. The child gets SIGTERM when the thread that started it dies
// (PR_SET_PDEATHSIG), so killing a batch stops its workers too instead of leaving them to add to
// the library behind a restarted batch. Not copyable; the destructor closes the socket (a worker
// then sees the end of its requests and exits) and waits for the child.
class ChildProcess {
 public:
  // Throws expcap::Error when the child cannot be started.
  explicit ChildProcess(const std::vector<std::string>& argv);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Sends `line` and a newline; false when the child has gone (no SIGPIPE).
  bool SendLine(const std::string& line);
  // The next line the child sent (without the newline); false at the end (the child closed its
  // side or died).
  bool ReadLine(std::string* line);
  // Closes the socket and waits for the child to end.
  ProcessResult Wait();

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string buffer_;
  bool waited_ = false;
  ProcessResult result_;
};

// The other end, in the child: the socket ChildProcess gave as stdin, moved to a private
// descriptor; stdin becomes /dev/null so that no command run in the worker reads the requests.
class ParentChannel {
 public:
  ParentChannel();  // throws expcap::Error when stdin is not a socket
  ~ParentChannel();
  ParentChannel(const ParentChannel&) = delete;
  ParentChannel& operator=(const ParentChannel&) = delete;
  bool SendLine(const std::string& line);
  bool ReadLine(std::string* line);

 private:
  int fd_ = -1;
  std::string buffer_;
};

// Runs `command` in this process with its stdout (file descriptor 1, and the C and C++ streams
// on it) written to `stdout_path` (truncated; empty: appended to `log_path`) and its stderr
// appended to `log_path`; both are restored afterwards. Returns what `command` returns. For a
// single-threaded caller (the worker between steps): descriptors are process-wide.
int RunRedirected(const std::function<int()>& command, const std::filesystem::path& stdout_path,
                  const std::filesystem::path& log_path);

}  // namespace expcap::batch
