// Spectral features of speech for the aligner (aligner.h): resampling, MFCCs with deltas
// normalised per utterance, and the log energy a voice-activity decision reads. Private to the
// speech subsystem.
#pragma once

#include <complex>
#include <cstdint>
#include <span>
#include <vector>

namespace labbra::features {

// Sample-rate conversion by a Kaiser-windowed sinc (linear phase, 12 zero crossings at the
// lower of the two rates, cut-off at 0.92 of its Nyquist frequency): 44.1 or 48 kHz recordings
// and espeak's 22.05 kHz meet Festival's 16 kHz on one clock. Deterministic, any pair of rates.
std::vector<float> resample(std::span<const int16_t> samples, int fromRate, int toRate);

// An in-place iterative radix-2 FFT (forward, unnormalised); a.size() is a power of two.
void fft(std::vector<std::complex<double>>& a);

struct FeatureOptions {
    int sampleRate = 16000;
    double hopS = 0.005;
    double windowS = 0.025;
    int melBands = 32;
    double lowHz = 60.0;
    double highHz = 7600.0;  // lowered for narrow-band recordings: both sides see the same band
    // The filter bank's frequencies times this (vocal-tract length normalisation: a longer vocal
    // tract puts its formants lower; 1.15 reads a man's voice the way a woman's reads at 1).
    double frequencyWarp = 1.0;
};

// Frames of kDims floats: log energy, c1-c12, then their deltas (regression over +-2 frames),
// then zeros (padding for the distance loop). Frame k spans [k hop, k hop + window).
constexpr int kStaticDims = 13;
constexpr int kDims = 32;
struct Features {
    double hopS = 0.005;
    double windowS = 0.025;
    std::vector<float> values;     // frames() x kDims
    std::vector<float> logEnergy;  // dB, one per frame, before normalisation
    size_t frames() const { return logEnergy.size(); }
    const float* frame(size_t k) const { return values.data() + k * kDims; }
    // The time a frame stands for: its centre.
    double frameTimeS(double k) const { return k * hopS + windowS / 2; }
};

// MFCCs (Hamming window, pre-emphasis 0.97, a 512-point FFT, triangular mel bands, DCT-II) with
// deltas; each dimension normalised to zero mean and unit variance over the utterance (cepstral
// mean and variance normalisation: the channel and the speaker's level drop out). Samples in
// 16-bit units at options.sampleRate.
Features computeFeatures(std::span<const float> samples, const FeatureOptions& options);

// Speech frames by energy: 1 where the log energy is above the 99.5th percentile - 40 dB, and
// above the 10th percentile + 10 dB when that is more than 25 dB under the 99.5th (a recording
// with silence or room noise in it), never above the 99.5th - 10 dB, never below an absolute
// floor (digital silence is never speech). A decision for the speech span and the silent
// stretches, not a phonetic one.
std::vector<uint8_t> speechFrames(const Features& features);

}  // namespace labbra::features
