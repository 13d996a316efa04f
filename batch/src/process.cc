#include "process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "expcap/base/error.h"

namespace expcap::batch {

ProcessResult RunProcess(const std::vector<std::string>& argv,
                         const std::filesystem::path& stdout_path,
                         const std::filesystem::path& stderr_path) {
  Require(!argv.empty(), "RunProcess: no program");
  // Everything the child needs is prepared before fork: between fork and exec in a multi-threaded
  // process only async-signal-safe calls are allowed (no allocation).
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::string out = stdout_path.string(), err = stderr_path.string();
  const bool separate_out = !stdout_path.empty();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw Error("cannot start " + argv[0] + ": " + std::strerror(errno));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(126);  // the parent died before prctl took effect
    const int fd_err = open(err.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    const int fd_out = separate_out
                           ? open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)
                           : fd_err;
    const int fd_in = open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (fd_out < 0 || fd_err < 0 || fd_in < 0) _exit(125);
    if (dup2(fd_in, 0) < 0 || dup2(fd_out, 1) < 0 || dup2(fd_err, 2) < 0) _exit(125);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error("waiting for " + argv[0] + ": " + std::strerror(errno));
  }
  ProcessResult r;
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
  }
  return r;
}

}  // namespace expcap::batch
