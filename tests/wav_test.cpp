// WAV audio: 16-bit PCM written and read back, the other PCM and float formats and channel
// counts read, and what cannot be read.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "labbra/speech/speech.h"

namespace {

TEST(Wav, RoundTripsAndRejectsWhatItCannotRead) {
    labbra::Audio a;
    a.sampleRate = 16000;
    for (int i = 0; i < 1000; ++i) a.samples.push_back(static_cast<int16_t>(i * 37 - 16000));
    auto back = labbra::parseWav(labbra::wavBytes(a), "a.wav");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->samples, a.samples);
    EXPECT_EQ(back->sampleRate, 16000);
    EXPECT_NEAR(back->durationS(), 1000.0 / 16000.0, 1e-12);
    EXPECT_NE(labbra::parseWav("not a wav", "b.wav").error().message.find("b.wav: not a RIFF/WAVE file"),
              std::string::npos);
    std::string twelveBit = labbra::wavBytes(a);
    twelveBit[34] = 12;  // bits per sample
    EXPECT_NE(labbra::parseWav(twelveBit, "c.wav").error().message.find("c.wav: only PCM (8, 16, 24 or 32 bits)"),
              std::string::npos);
    std::string adpcm = labbra::wavBytes(a);
    adpcm[20] = 2;  // format tag: Microsoft ADPCM
    EXPECT_NE(labbra::parseWav(adpcm, "d.wav").error().message.find("format 2"), std::string::npos);
}

// A WAV of any common sample format and channel count, written by hand: the header, then
// `channels` interleaved copies of each sample (the right channel negated when there are two, so
// a mix-down that does not average shows).
std::string wavOf(const std::vector<double>& mono, int rate, int channels, int bits, bool ieeeFloat) {
    std::string data;
    auto put = [&](uint64_t v, int bytes) {
        for (int k = 0; k < bytes; ++k) data += static_cast<char>((v >> (8 * k)) & 0xFF);
    };
    for (double x : mono)
        for (int c = 0; c < channels; ++c) {
            const double v = (channels == 2 && c == 1) ? x * 0.5 : x;  // full scale +-1
            if (ieeeFloat && bits == 32) {
                const float f = static_cast<float>(v);
                uint32_t u;
                std::memcpy(&u, &f, 4);
                put(u, 4);
            } else if (ieeeFloat) {
                uint64_t u;
                std::memcpy(&u, &v, 8);
                put(u, 8);
            } else if (bits == 8) {
                put(static_cast<uint64_t>(std::clamp(std::lround(v * 128.0), -128L, 127L) + 128), 1);
            } else {
                const int64_t q = std::llround(v * double((int64_t(1) << (bits - 1)) - 1));
                put(static_cast<uint64_t>(q), bits / 8);
            }
        }
    std::string h = "RIFF";
    auto put32 = [&](uint32_t v) {
        for (int k = 0; k < 4; ++k) h += static_cast<char>((v >> (8 * k)) & 0xFF);
    };
    auto put16 = [&](uint16_t v) {
        for (int k = 0; k < 2; ++k) h += static_cast<char>((v >> (8 * k)) & 0xFF);
    };
    put32(static_cast<uint32_t>(36 + data.size()));
    h += "WAVEfmt ";
    put32(16);
    put16(ieeeFloat ? 3 : 1);
    put16(static_cast<uint16_t>(channels));
    put32(static_cast<uint32_t>(rate));
    put32(static_cast<uint32_t>(rate * channels * bits / 8));
    put16(static_cast<uint16_t>(channels * bits / 8));
    put16(static_cast<uint16_t>(bits));
    h += "data";
    put32(static_cast<uint32_t>(data.size()));
    return h + data;
}

TEST(Wav, ReadsEveryCommonSampleFormatAndMixesChannelsDown) {
    std::vector<double> mono;
    for (int i = 0; i < 441; ++i) mono.push_back(0.6 * std::sin(2 * 3.14159265358979 * 440.0 * i / 44100.0));
    struct Case {
        int bits;
        bool ieeeFloat;
        int channels;
        double tolerance;  // in 16-bit units
    };
    for (const Case c : {Case{8, false, 1, 130}, Case{16, false, 2, 1.5}, Case{24, false, 1, 1.5},
                         Case{32, false, 6, 1.5}, Case{32, true, 2, 1}, Case{64, true, 1, 1}}) {
        const std::string name = std::to_string(c.bits) + (c.ieeeFloat ? "f" : "i") + "x" + std::to_string(c.channels);
        auto a = labbra::parseWav(wavOf(mono, 44100, c.channels, c.bits, c.ieeeFloat), name);
        ASSERT_TRUE(a) << a.error().message;
        EXPECT_EQ(a->sampleRate, 44100) << name;
        ASSERT_EQ(a->samples.size(), mono.size()) << name;
        // Two channels: the right is half the left, so the mix is 0.75 of it.
        const double gain = c.channels == 2 ? 0.75 : 1.0;
        double worst = 0;
        for (size_t i = 0; i < mono.size(); ++i)
            worst = std::max(worst, std::abs(a->samples[i] - mono[i] * gain * 32767.0));
        EXPECT_LE(worst, c.tolerance) << name;
    }
}

}  // namespace

namespace {

// Power in a band of frequencies (Hz) by a direct DFT over one window: enough for a test.
double bandPower(const std::vector<double>& x, int rate, double lo, double hi) {
    double total = 0;
    for (double f = lo; f < hi; f += 50) {
        double re = 0, im = 0;
        for (size_t n = 0; n < x.size(); ++n) {
            re += x[n] * std::cos(2 * 3.14159265358979 * f * double(n) / rate);
            im -= x[n] * std::sin(2 * 3.14159265358979 * f * double(n) / rate);
        }
        total += re * re + im * im;
    }
    return total;
}

}  // namespace

TEST(SpeechShapedNoise, HasTheSpectrumOfTheSpeechUnitRmsAndNoSeam) {
    // "Speech": a low tone loud, a high tone 20 dB softer.
    labbra::Audio speech;
    speech.sampleRate = 16000;
    for (int n = 0; n < 16000; ++n)
        speech.samples.push_back(int16_t(std::lround(8000 * std::sin(2 * 3.14159265358979 * 400.0 * n / 16000) +
                                                     800 * std::sin(2 * 3.14159265358979 * 3000.0 * n / 16000))));
    auto noise = labbra::speechShapedNoise(std::span(&speech, 1), 1 << 14, 7);
    ASSERT_TRUE(noise) << noise.error().message;
    ASSERT_EQ(noise->size(), size_t(1) << 14);
    double sum = 0;
    for (float v : *noise) sum += double(v) * v;
    EXPECT_NEAR(std::sqrt(sum / double(noise->size())), 1.0, 1e-6);
    // Its power is where the speech's is: about 20 dB more around 400 Hz than around 3 kHz, and
    // little between.
    std::vector<double> window(noise->begin(), noise->begin() + 4096);
    const double low = bandPower(window, 16000, 300, 500), high = bandPower(window, 16000, 2900, 3100);
    const double between = bandPower(window, 16000, 1400, 1600);
    EXPECT_NEAR(10 * std::log10(low / high), 20.0, 4.0);
    EXPECT_GT(10 * std::log10(high / between), 10.0);
    // Periodic: the step from the last sample to the first is an ordinary step.
    double meanStep = 0;
    for (size_t i = 1; i < noise->size(); ++i) meanStep += std::abs((*noise)[i] - (*noise)[i - 1]);
    meanStep /= double(noise->size() - 1);
    EXPECT_LT(std::abs(noise->front() - noise->back()), 5 * meanStep);
    // The same seed, the same noise; another seed, other noise.
    auto same = labbra::speechShapedNoise(std::span(&speech, 1), 1 << 14, 7);
    auto other = labbra::speechShapedNoise(std::span(&speech, 1), 1 << 14, 8);
    ASSERT_TRUE(same && other);
    EXPECT_EQ(*same, *noise);
    EXPECT_NE(*other, *noise);
    // What it cannot make from.
    EXPECT_FALSE(labbra::speechShapedNoise({}, 1 << 14, 1));
    EXPECT_FALSE(labbra::speechShapedNoise(std::span(&speech, 1), 1000, 1));  // not a power of two
    labbra::Audio silent;
    silent.samples.assign(4000, 0);
    auto quiet = labbra::speechShapedNoise(std::span(&silent, 1), 1 << 12, 1);
    ASSERT_FALSE(quiet);
    EXPECT_NE(quiet.error().message.find("silent"), std::string::npos) << quiet.error().message;
}
