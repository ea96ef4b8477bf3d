// Speech-shaped noise (speech.h): the long-term average spectrum of the recordings, then one
// long inverse FFT with that magnitude and random phases.
#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

#include "labbra/speech/speech.h"
#include "speech/audio_features.h"
#include "util/random.h"

namespace labbra {

Result<std::vector<float>> speechShapedNoise(std::span<const Audio> speech, size_t length, uint64_t seed) {
    if (length < 1024 || length > (size_t(1) << 22) || (length & (length - 1)) != 0)
        return makeError("speech-shaped noise: the length must be a power of two within 2^10-2^22, not " +
                         std::to_string(length));
    if (speech.empty()) return makeError("speech-shaped noise: no recordings to take the spectrum from");
    const int rate = speech.front().sampleRate;
    for (const Audio& a : speech)
        if (a.sampleRate != rate)
            return makeError("speech-shaped noise: the recordings have different sample rates (" +
                             std::to_string(rate) + " and " + std::to_string(a.sampleRate) + " Hz)");
    // The long-term average spectrum: 64 ms Hann frames, half overlapping, power averaged over
    // every frame of every recording (a recording shorter than a frame is one zero-padded frame).
    size_t frame = 1;
    while (frame < size_t(std::lround(0.064 * rate))) frame <<= 1;
    const size_t bins = frame / 2 + 1;
    std::vector<double> power(bins, 0.0), window(frame);
    for (size_t i = 0; i < frame; ++i)
        window[i] = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * double(i) / double(frame));
    std::vector<std::complex<double>> buffer(frame);
    size_t frames = 0;
    for (const Audio& a : speech) {
        const size_t n = a.samples.size();
        for (size_t start = 0; start == 0 || start + frame <= n; start += frame / 2) {
            for (size_t i = 0; i < frame; ++i)
                buffer[i] = start + i < n ? window[i] * double(a.samples[start + i]) : 0.0;
            features::fft(buffer);
            for (size_t k = 0; k < bins; ++k) power[k] += std::norm(buffer[k]);
            ++frames;
            if (n < frame) break;
        }
    }
    if (frames == 0) return makeError("speech-shaped noise: the recordings have no samples");
    double total = 0;
    for (double p : power) total += p;
    if (!(total > 0)) return makeError("speech-shaped noise: the recordings are silent");
    // The noise: each of its frequencies gets the spectrum's magnitude there (linear
    // interpolation between the frame's bins) and a uniformly random phase; DC and Nyquist are 0.
    Random random{seed ^ 0x5eed5eed5eed5eedull};
    std::vector<std::complex<double>> spectrum(length, 0.0);
    for (size_t k = 1; k < length / 2; ++k) {
        const double at = double(k) * double(frame) / double(length);
        const size_t lo = std::min(size_t(at), bins - 2);
        const double f = at - double(lo);
        const double magnitude = std::sqrt((1 - f) * power[lo] + f * power[lo + 1]);
        const double phase = 2 * std::numbers::pi * random.uniform();
        spectrum[k] = std::polar(magnitude, phase);
        spectrum[length - k] = std::conj(spectrum[k]);
    }
    // The inverse transform as the forward one of the conjugate: the result is real.
    for (auto& x : spectrum) x = std::conj(x);
    features::fft(spectrum);
    std::vector<float> noise(length);
    double sumSquares = 0;
    for (size_t i = 0; i < length; ++i) sumSquares += spectrum[i].real() * spectrum[i].real();
    const double rms = std::sqrt(sumSquares / double(length));
    if (!(rms > 0)) return makeError("speech-shaped noise: the recordings are silent");
    for (size_t i = 0; i < length; ++i) noise[i] = float(spectrum[i].real() / rms);
    return noise;
}

}  // namespace labbra
