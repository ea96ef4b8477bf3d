// What every benchmark program shares: the heap settings the CLI uses, and peak RSS.
#pragma once

#include <malloc.h>
#include <sys/resource.h>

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

}  // namespace labbra::bench
