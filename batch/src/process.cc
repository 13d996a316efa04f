#include "process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>

#include "expcap/base/error.h"

namespace expcap::batch {
namespace {

bool SendAll(int fd, const std::string& line) {
  const std::string data = line + "\n";
  size_t sent = 0;
  while (sent < data.size()) {
    // MSG_NOSIGNAL: a peer that died is a false return, not a SIGPIPE that kills this process.
    const ssize_t n = send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

bool ReadOneLine(int fd, std::string* buffer, std::string* line) {
  for (;;) {
    const size_t newline = buffer->find('\n');
    if (newline != std::string::npos) {
      *line = buffer->substr(0, newline);
      buffer->erase(0, newline + 1);
      return true;
    }
    char chunk[65536];
    const ssize_t n = recv(fd, chunk, sizeof(chunk), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;  // the end (a partial last line is dropped: the peer died)
    buffer->append(chunk, static_cast<size_t>(n));
  }
}

}  // namespace

ChildProcess::ChildProcess(const std::vector<std::string>& argv) {
  Require(!argv.empty(), "ChildProcess: no program");
  // Everything the child needs is prepared before fork: between fork and exec in a multi-threaded
  // process only async-signal-safe calls are allowed (no allocation).
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  int fds[2];
  // CLOEXEC: a worker started by another thread at the same moment does not inherit this pair.
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0) {
    throw Error("cannot start " + argv[0] + ": socketpair: " + std::strerror(errno));
  }
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    const int e = errno;
    close(fds[0]);
    close(fds[1]);
    throw Error("cannot start " + argv[0] + ": " + std::strerror(e));
  }
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(126);  // the parent died before prctl took effect
    const int fd_null = open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (fd_null < 0) _exit(125);
    if (dup2(fds[1], 0) < 0 || dup2(fd_null, 1) < 0) _exit(125);
    execv(args[0], args.data());
    _exit(127);
  }
  close(fds[1]);
  pid_ = pid;
  fd_ = fds[0];
}

ChildProcess::~ChildProcess() {
  try {
    Wait();
  } catch (...) {
  }
}

bool ChildProcess::SendLine(const std::string& line) { return fd_ >= 0 && SendAll(fd_, line); }

bool ChildProcess::ReadLine(std::string* line) {
  return fd_ >= 0 && ReadOneLine(fd_, &buffer_, line);
}

ProcessResult ChildProcess::Wait() {
  if (waited_) return result_;
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0) {
    if (errno != EINTR) throw Error("waiting for a batch worker: " + std::string(std::strerror(errno)));
  }
  waited_ = true;
  if (WIFEXITED(status)) {
    result_.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result_.signal = WTERMSIG(status);
  }
  return result_;
}

ParentChannel::ParentChannel() {
  struct stat st {};
  Require(fstat(0, &st) == 0 && S_ISSOCK(st.st_mode),
          "batch-worker is started by `expcap batch` (its stdin is not the batch's socket)");
  fd_ = fcntl(0, F_DUPFD_CLOEXEC, 3);
  Require(fd_ >= 0, "batch-worker: cannot take over its socket");
  const int fd_null = open("/dev/null", O_RDONLY | O_CLOEXEC);
  Require(fd_null >= 0 && dup2(fd_null, 0) == 0, "batch-worker: cannot open /dev/null");
  close(fd_null);
}

ParentChannel::~ParentChannel() {
  if (fd_ >= 0) close(fd_);
}

bool ParentChannel::SendLine(const std::string& line) { return SendAll(fd_, line); }

bool ParentChannel::ReadLine(std::string* line) { return ReadOneLine(fd_, &buffer_, line); }

int RunRedirected(const std::function<int()>& command, const std::filesystem::path& stdout_path,
                  const std::filesystem::path& log_path) {
  std::fflush(nullptr);
  std::cout.flush();
  std::cerr.flush();
  const int fd_err = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  Require(fd_err >= 0, "cannot open " + log_path.string() + ": " + std::strerror(errno));
  const int fd_out =
      stdout_path.empty()
          ? fd_err
          : open(stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_out < 0) {
    const int e = errno;
    close(fd_err);
    throw Error("cannot open " + stdout_path.string() + ": " + std::strerror(e));
  }
  const int saved_out = fcntl(1, F_DUPFD_CLOEXEC, 3), saved_err = fcntl(2, F_DUPFD_CLOEXEC, 3);
  Require(saved_out >= 0 && saved_err >= 0 && dup2(fd_out, 1) == 1 && dup2(fd_err, 2) == 2,
          "cannot redirect a step's output to " + log_path.string());
  int code = 3;
  try {
    code = command();
  } catch (...) {
    code = 3;  // the command prints its own errors; anything escaping it is a failure too
  }
  std::fflush(nullptr);
  std::cout.flush();
  std::cerr.flush();
  dup2(saved_out, 1);
  dup2(saved_err, 2);
  close(saved_out);
  close(saved_err);
  if (fd_out != fd_err) close(fd_out);
  close(fd_err);
  return code;
}

}  // namespace expcap::batch
