#include "util/subprocess.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

extern char** environ;

namespace labbra {

Result<ChildProcess> ChildProcess::start(const std::vector<std::string>& argv, ChildStreams streams) {
    if (argv.empty()) return makeError("no program to start");
    // ours: the parent's end; theirs: the child's, closed in the parent once it is spawned.
    int ends[2];
    const bool socket = streams == ChildStreams::SharedSocket;
    if ((socket ? ::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, ends) : ::pipe2(ends, O_CLOEXEC)) != 0)
        return makeError(std::string("cannot connect to the program: ") + std::strerror(errno));
    const int ours = socket ? ends[0] : ends[1], theirs = socket ? ends[1] : ends[0];
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, theirs, 0);
    if (socket) {
        posix_spawn_file_actions_adddup2(&actions, theirs, 1);
        posix_spawn_file_actions_adddup2(&actions, theirs, 2);
    } else {
        posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
        posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    }
    std::vector<std::string> args = argv;
    std::vector<char*> pointers;
    for (auto& a : args) pointers.push_back(a.data());
    pointers.push_back(nullptr);
    ChildProcess child;
    const int rc = posix_spawnp(&child.pid_, args[0].c_str(), &actions, nullptr, pointers.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(theirs);
    if (rc != 0) {
        ::close(ours);
        child.pid_ = -1;
        return makeError(std::strerror(rc));
    }
    child.fd_ = ours;
    return child;
}

ChildProcess::ChildProcess(ChildProcess&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)), fd_(std::exchange(other.fd_, -1)) {}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
    if (this != &other) {
        stop(0.0);
        pid_ = std::exchange(other.pid_, -1);
        fd_ = std::exchange(other.fd_, -1);
    }
    return *this;
}

ChildProcess::~ChildProcess() { stop(0.0); }

void ChildProcess::closeFd() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

Result<bool> ChildProcess::wait() {
    closeFd();
    if (pid_ <= 0) return makeError("the program is not running");
    int status = 0;
    pid_t r;
    while ((r = ::waitpid(pid_, &status, 0)) < 0 && errno == EINTR) {}
    pid_ = -1;
    if (r < 0) return makeError(std::string("waiting for the program failed: ") + std::strerror(errno));
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

void ChildProcess::stop(double graceS) {
    if (pid_ > 0) {
        bool exited = false;
        for (double waited = 0; waited < graceS && !exited; waited += 0.01) {
            exited = ::waitpid(pid_, nullptr, WNOHANG) == pid_;
            if (!exited) ::usleep(10000);
        }
        if (!exited) {
            ::kill(pid_, SIGKILL);
            while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {}
        }
        pid_ = -1;
    }
    closeFd();
}

}  // namespace labbra
