// Child processes (ffmpeg, Festival) started without a shell, so no argument is ever interpreted,
// with their standard streams connected the way each caller needs. Private to the engine.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "labbra/util/result.h"

namespace labbra {

enum class ChildStreams : uint8_t {
    // fd() writes the child's standard input; its output and errors are discarded (an encoder).
    InputPipeOutputDiscarded,
    // fd() is one socket carrying the child's standard input, output and errors (an interpreter).
    SharedSocket,
};

class ChildProcess {
public:
    // argv[0] is looked up in PATH. The error is the system's reason (e.g. "No such file or
    // directory"); the caller says what to install.
    static Result<ChildProcess> start(const std::vector<std::string>& argv, ChildStreams streams);
    ChildProcess() = default;
    ChildProcess(ChildProcess&& other) noexcept;
    ChildProcess& operator=(ChildProcess&& other) noexcept;
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;
    ~ChildProcess();  // a child still running is killed and reaped: never a zombie, never a hang

    int fd() const { return fd_; }
    bool running() const { return pid_ > 0; }
    void closeFd();
    // Waits for the child to exit; true when it exited with status 0.
    Result<bool> wait();
    // Gives the child up to `graceS` seconds to exit by itself, then kills it; reaps it either way.
    void stop(double graceS);

private:
    pid_t pid_ = -1;
    int fd_ = -1;
};

}  // namespace labbra
