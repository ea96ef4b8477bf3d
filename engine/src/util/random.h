// A seeded random generator whose sequence is the same on every platform and standard library
// (the standard distributions are implementation-defined, so evaluation could not be bit-stable).
// Private to the engine.
#pragma once

#include <cmath>
#include <cstdint>

namespace labbra {

// splitmix64, with uniform and normal draws built on it.
struct Random {
    uint64_t state;
    double uniform() {  // [0, 1)
        uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return double(z >> 11) * (1.0 / 9007199254740992.0);
    }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    double normal() {  // Box-Muller, one value per call
        const double u = 1.0 - uniform(), v = uniform();
        return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
    }
};

}  // namespace labbra
