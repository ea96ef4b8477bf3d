// Resampling and MFCC features for the aligner (audio_features.h).
#include "speech/audio_features.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <numeric>

namespace labbra::features {

namespace {

// The zeroth-order modified Bessel function, for the Kaiser window (its power series converges
// fast for the beta used here).
double besselI0(double x) {
    double sum = 1, term = 1;
    for (int k = 1; k < 40; ++k) {
        term *= (x / (2 * k)) * (x / (2 * k));
        sum += term;
        if (term < 1e-12 * sum) break;
    }
    return sum;
}

}  // namespace

std::vector<float> resample(std::span<const int16_t> samples, int fromRate, int toRate) {
    std::vector<float> out;
    if (samples.empty() || fromRate <= 0 || toRate <= 0) return out;
    if (fromRate == toRate) {
        out.assign(samples.begin(), samples.end());
        return out;
    }
    const int g = std::gcd(fromRate, toRate);
    const long up = toRate / g, down = fromRate / g;  // out[n] = in[n * down / up]
    const double ratio = double(toRate) / fromRate;
    // The cut-off, relative to the input rate: below the lower of the two Nyquist frequencies.
    const double cutoff = 0.92 * 0.5 * std::min(1.0, ratio);
    constexpr int kZeroCrossings = 12;
    const double halfWidth = kZeroCrossings / (2 * cutoff);  // in input samples
    const int taps = static_cast<int>(std::ceil(halfWidth));
    constexpr double kBeta = 8.0;
    const double i0Beta = besselI0(kBeta);
    const size_t outCount = static_cast<size_t>((samples.size() * uint64_t(up)) / uint64_t(down));
    out.resize(outCount);
    // One filter per output phase (n * down mod up), in a table. Rates with many phases (16001 Hz,
    // 383999 Hz) share 4096 of them: the output's position is then rounded by at most 1/4096 of
    // an input sample, far below anything audible, and the cost stays that of a table.
    const long phases = std::min<long>(up, 4096);
    std::vector<float> table;
    const int width = 2 * taps + 1;
    auto weight = [&](double offset) {  // offset: input position minus the output's exact position
        const double x = offset / halfWidth;
        if (std::abs(x) >= 1) return 0.0;
        const double arg = 2 * cutoff * offset;
        const double sinc = arg == 0 ? 1.0 : std::sin(std::numbers::pi * arg) / (std::numbers::pi * arg);
        return 2 * cutoff * sinc * besselI0(kBeta * std::sqrt(1 - x * x)) / i0Beta;
    };
    table.resize(size_t(phases) * size_t(width));
    for (long phase = 0; phase < phases; ++phase) {
        const double frac = double(phase) / double(phases);
        for (int t = 0; t < width; ++t) table[size_t(phase) * width + t] = float(weight(double(t - taps) - frac));
    }
    const long last = static_cast<long>(samples.size()) - 1;
    for (size_t n = 0; n < outCount; ++n) {
        const uint64_t num = uint64_t(n) * uint64_t(down);
        const long base = static_cast<long>(num / uint64_t(up));
        const long phase = static_cast<long>(num % uint64_t(up));
        const long tablePhase = static_cast<long>((uint64_t(phase) * uint64_t(phases)) / uint64_t(up));
        double acc = 0;
        for (int t = 0; t < width; ++t) {
            const long at = base + t - taps;
            if (at < 0 || at > last) continue;
            const double w = table[size_t(tablePhase) * width + t];
            acc += w * samples[size_t(at)];
        }
        out[n] = static_cast<float>(acc);
    }
    return out;
}

void fft(std::vector<std::complex<double>>& a) {
    const size_t n = a.size();
    for (size_t i = 1, j = 0; i < n; ++i) {
        size_t bit = n >> 1;
        for (; j & bit; bit >>= 1) j ^= bit;
        j ^= bit;
        if (i < j) std::swap(a[i], a[j]);
    }
    for (size_t len = 2; len <= n; len <<= 1) {
        const double angle = -2 * std::numbers::pi / double(len);
        const std::complex<double> step(std::cos(angle), std::sin(angle));
        for (size_t i = 0; i < n; i += len) {
            std::complex<double> w(1, 0);
            for (size_t k = 0; k < len / 2; ++k) {
                const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * w;
                a[i + k] = u + v;
                a[i + k + len / 2] = u - v;
                w *= step;
            }
        }
    }
}

namespace {

double hzToMel(double hz) { return 2595.0 * std::log10(1.0 + hz / 700.0); }
double melToHz(double mel) { return 700.0 * (std::pow(10.0, mel / 2595.0) - 1.0); }

}  // namespace

Features computeFeatures(std::span<const float> samples, const FeatureOptions& options) {
    Features f;
    f.hopS = options.hopS;
    f.windowS = options.windowS;
    const int rate = options.sampleRate;
    const size_t hop = static_cast<size_t>(std::lround(options.hopS * rate));
    const size_t window = static_cast<size_t>(std::lround(options.windowS * rate));
    if (samples.size() < window || hop == 0) return f;
    const size_t frames = 1 + (samples.size() - window) / hop;
    size_t fftSize = 1;
    while (fftSize < window) fftSize <<= 1;
    const size_t bins = fftSize / 2 + 1;

    std::vector<double> hamming(window);
    for (size_t k = 0; k < window; ++k)
        hamming[k] = 0.54 - 0.46 * std::cos(2 * std::numbers::pi * double(k) / double(window - 1));
    // Triangular mel filters between lowHz and highHz.
    const int bands = options.melBands;
    const double melLow = hzToMel(options.lowHz), melHigh = hzToMel(options.highHz);
    std::vector<double> edgesBin(size_t(bands) + 2);
    for (int b = 0; b < bands + 2; ++b)
        edgesBin[size_t(b)] =
            std::min(melToHz(melLow + (melHigh - melLow) * b / (bands + 1)) * options.frequencyWarp, 0.5 * rate) *
            double(fftSize) / rate;
    std::vector<std::vector<double>> filter(size_t(bands), std::vector<double>(bins, 0.0));
    std::vector<size_t> firstBin(size_t(bands), bins), endBin(size_t(bands), 0);
    for (int b = 0; b < bands; ++b)
        for (size_t k = 0; k < bins; ++k) {
            const double l = edgesBin[size_t(b)], c = edgesBin[size_t(b) + 1], r = edgesBin[size_t(b) + 2];
            const double x = double(k);
            if (x > l && x < c)
                filter[size_t(b)][k] = (x - l) / (c - l);
            else if (x >= c && x < r)
                filter[size_t(b)][k] = (r - x) / (r - c);
            if (filter[size_t(b)][k] != 0) {
                firstBin[size_t(b)] = std::min(firstBin[size_t(b)], k);
                endBin[size_t(b)] = k + 1;
            }
        }
    // DCT-II rows for c1..c12.
    std::vector<std::vector<double>> dct(kStaticDims, std::vector<double>(size_t(bands)));
    for (int c = 1; c < kStaticDims; ++c)
        for (int b = 0; b < bands; ++b)
            dct[size_t(c)][size_t(b)] = std::cos(std::numbers::pi * c * (b + 0.5) / bands) * std::sqrt(2.0 / bands);

    std::vector<float> statics(frames * kStaticDims);
    f.logEnergy.resize(frames);
    std::vector<std::complex<double>> buffer(fftSize);
    std::vector<double> logMel(static_cast<size_t>(bands));
    for (size_t fr = 0; fr < frames; ++fr) {
        const float* x = samples.data() + fr * hop;
        double energy = 0;
        for (size_t k = 0; k < window; ++k) energy += double(x[k]) * x[k];
        f.logEnergy[fr] = static_cast<float>(10.0 * std::log10(energy / double(window) + 1.0));
        std::fill(buffer.begin(), buffer.end(), std::complex<double>(0, 0));
        for (size_t k = 0; k < window; ++k) {
            const double emphasised = x[k] - 0.97 * (k > 0 ? x[k - 1] : (fr * hop > 0 ? x[-1] : 0.0f));
            buffer[k] = emphasised * hamming[k];
        }
        fft(buffer);
        for (int b = 0; b < bands; ++b) {
            double e = 0;
            for (size_t k = firstBin[size_t(b)]; k < endBin[size_t(b)]; ++k)
                e += filter[size_t(b)][k] * std::norm(buffer[k]);
            // A floor 60 dB under a full-scale band keeps digital silence finite and quiet.
            logMel[size_t(b)] = std::log(e + 1e2);
        }
        float* s = statics.data() + fr * kStaticDims;
        s[0] = f.logEnergy[fr] * float(std::log(10.0) / 10.0);  // natural-log units, like the cepstra
        for (int c = 1; c < kStaticDims; ++c) {
            double v = 0;
            for (int b = 0; b < bands; ++b) v += dct[size_t(c)][size_t(b)] * logMel[size_t(b)];
            s[c] = static_cast<float>(v);
        }
    }
    // Deltas: the regression slope over +-2 frames, ends clamped.
    f.values.assign(frames * kDims, 0.0f);
    const long last = static_cast<long>(frames) - 1;
    for (size_t fr = 0; fr < frames; ++fr) {
        float* v = f.values.data() + fr * kDims;
        std::copy_n(statics.data() + fr * kStaticDims, kStaticDims, v);
        for (int c = 0; c < kStaticDims; ++c) {
            double num = 0;
            for (int d = 1; d <= 2; ++d) {
                const long after = std::min<long>(last, long(fr) + d), before = std::max<long>(0, long(fr) - d);
                num += d * (statics[size_t(after) * kStaticDims + c] - statics[size_t(before) * kStaticDims + c]);
            }
            v[kStaticDims + c] = static_cast<float>(num / 10.0);
        }
    }
    // Mean and variance normalisation per dimension over the utterance.
    for (int c = 0; c < 2 * kStaticDims; ++c) {
        double sum = 0, sum2 = 0;
        for (size_t fr = 0; fr < frames; ++fr) sum += f.values[fr * kDims + c];
        const double mean = sum / double(frames);
        for (size_t fr = 0; fr < frames; ++fr) {
            const double d = f.values[fr * kDims + c] - mean;
            sum2 += d * d;
        }
        const double scale = 1.0 / std::sqrt(sum2 / double(frames) + 1e-8);
        for (size_t fr = 0; fr < frames; ++fr)
            f.values[fr * kDims + c] = static_cast<float>((f.values[fr * kDims + c] - mean) * scale);
    }
    return f;
}

std::vector<uint8_t> speechFrames(const Features& features) {
    std::vector<uint8_t> speech(features.frames(), 0);
    if (speech.empty()) return speech;
    std::vector<float> sorted = features.logEnergy;
    std::sort(sorted.begin(), sorted.end());
    auto percentile = [&](double p) { return sorted[static_cast<size_t>(p * double(sorted.size() - 1))]; };
    // The loud end: the 99.5th percentile, so that speech is found when it is a few percent of a
    // long recording. The quiet end (the 10th percentile: room noise, or digital silence) counts
    // only when it is well below the loud end; a recording trimmed to its speech has none.
    const float p10 = percentile(0.10), top = percentile(0.995);
    const float noiseFloor = top - p10 > 25.0f ? p10 + 10.0f : -1e9f;
    // 20 dB in 16-bit units is an RMS of 3 LSB: below it there is nothing to hear.
    const float threshold = std::max({std::min(std::max(noiseFloor, top - 40.0f), top - 10.0f), 20.0f});
    for (size_t k = 0; k < speech.size(); ++k) speech[k] = features.logEnergy[k] > threshold;
    return speech;
}

}  // namespace labbra::features
