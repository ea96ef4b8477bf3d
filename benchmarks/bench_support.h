// What every benchmark program shares: the heap settings the CLI uses, peak RSS, and a command
// run as a process of its own (its wall time and peak RSS).
#pragma once

#include <fcntl.h>
#include <malloc.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

extern char** environ;

namespace labbra::bench {

// As cli/main.cpp does: frame buffers stay on the heap, and the heap is not trimmed after every
// frame (without both, page faults and trims cost ~35 ms per 512x512 frame: measured). Programs
// that time rendering must match the CLI or they measure glibc, not the engine.
inline void useTheCliHeapSettings() {
    mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
    mallopt(M_TRIM_THRESHOLD, 64 * 1024 * 1024);
}

inline long peakRssMb() {
    rusage r{};
    getrusage(RUSAGE_SELF, &r);
    return r.ru_maxrss / 1024;
}

struct RunResult {
    double wallS = 0;
    long maxRssKb = 0;  // the largest process of the command's tree (the kernel's ru_maxrss)
    int status = -1;    // the exit status, -1 when it did not start or was killed
};

// Runs args[0] (a path) with its output discarded.
inline RunResult runCommand(const std::vector<std::string>& args) {
    std::vector<std::string> copy = args;
    std::vector<char*> argv;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    RunResult r;
    const auto start = std::chrono::steady_clock::now();
    const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (spawned != 0) return r;
    int status = 0;
    rusage usage{};
    wait4(pid, &status, 0, &usage);
    r.wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.maxRssKb = usage.ru_maxrss;
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

}  // namespace labbra::bench
