// RIFF/WAVE audio in (PCM 8-32 bits, IEEE float, any channels, mixed down to 16-bit mono) and
// 16-bit PCM out (speech.h).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "labbra/speech/speech.h"

namespace labbra {

namespace {
uint32_t le32(std::string_view b, size_t at) {
    return uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8 | uint32_t(uint8_t(b[at + 2])) << 16 |
           uint32_t(uint8_t(b[at + 3])) << 24;
}
uint16_t le16(std::string_view b, size_t at) { return uint16_t(uint8_t(b[at]) | uint8_t(b[at + 1]) << 8); }
// One sample in 16-bit units: 8-bit WAV is unsigned, the wider integers are signed little-endian,
// floats are +-1 full scale (NaN reads as silence, overflow clips).
double sampleAs16Bit(std::string_view b, size_t at, int bits, bool ieeeFloat) {
    if (ieeeFloat) {
        double v = 0;
        if (bits == 32) {
            const uint32_t u = le32(b, at);
            float x;
            std::memcpy(&x, &u, 4);
            v = x;
        } else {
            const uint64_t u = uint64_t(le32(b, at)) | uint64_t(le32(b, at + 4)) << 32;
            std::memcpy(&v, &u, 8);
        }
        return std::isfinite(v) ? std::clamp(v, -1.0, 1.0) * 32767.0 : 0.0;
    }
    switch (bits) {
        case 8: return (double(uint8_t(b[at])) - 128.0) * 256.0;
        case 16: return double(int16_t(le16(b, at)));
        case 24: {
            const int32_t v = int32_t(uint32_t(uint8_t(b[at])) << 8 | uint32_t(uint8_t(b[at + 1])) << 16 |
                                      uint32_t(uint8_t(b[at + 2])) << 24);
            return double(v) / 65536.0;
        }
        default: return double(int32_t(le32(b, at))) / 65536.0;
    }
}
void put32(std::string& s, uint32_t v) {
    for (int k = 0; k < 4; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
}
void put16(std::string& s, uint16_t v) {
    for (int k = 0; k < 2; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
}
}  // namespace

Result<Audio> parseWav(std::string_view b, std::string_view source) {
    const std::string src(source);
    if (b.size() < 12 || b.substr(0, 4) != "RIFF" || b.substr(8, 4) != "WAVE")
        return makeError(src + ": not a RIFF/WAVE file");
    size_t at = 12;
    int channels = 0, bits = 0, format = 0;
    uint32_t rate = 0;
    bool haveFormat = false;
    while (at + 8 <= b.size()) {
        const std::string_view id = b.substr(at, 4);
        const uint32_t size = le32(b, at + 4);
        at += 8;
        const size_t available = b.size() - at;
        if (id == "fmt ") {
            if (size < 16 || size > available) return makeError(src + ": malformed 'fmt ' chunk");
            format = le16(b, at);
            channels = le16(b, at + 2);
            rate = le32(b, at + 4);
            bits = le16(b, at + 14);
            if (format == 0xFFFE && size >= 40) format = le16(b, at + 24);  // WAVE_FORMAT_EXTENSIBLE: the sub-format
            haveFormat = true;
        } else if (id == "data") {
            if (!haveFormat) return makeError(src + ": the 'data' chunk comes before 'fmt '");
            const bool pcm = format == 1 && (bits == 8 || bits == 16 || bits == 24 || bits == 32);
            const bool ieeeFloat = format == 3 && (bits == 32 || bits == 64);
            if (!pcm && !ieeeFloat)
                return makeError(
                    src + ": only PCM (8, 16, 24 or 32 bits) and IEEE float (32 or 64 bits) WAV is supported (format " +
                    std::to_string(format) + ", " + std::to_string(bits) + " bits)");
            if (channels < 1 || channels > 64)
                return makeError(src + ": " + std::to_string(channels) + " channels is not supported");
            if (rate < 1000 || rate > 384000)
                return makeError(src + ": sample rate " + std::to_string(rate) + " Hz is out of range");
            // A truncated data chunk (a recorder killed mid-write) keeps the samples present.
            const size_t bytesPerSample = size_t(bits) / 8;
            const size_t bytes = std::min<size_t>(size, available);
            const size_t frames = bytes / (bytesPerSample * size_t(channels));
            Audio a;
            a.sampleRate = static_cast<int>(rate);
            a.samples.resize(frames);
            for (size_t f = 0; f < frames; ++f) {
                double sum = 0;  // the channels mixed down, in 16-bit units
                for (int c = 0; c < channels; ++c)
                    sum += sampleAs16Bit(b, at + bytesPerSample * (f * size_t(channels) + size_t(c)), bits, ieeeFloat);
                a.samples[f] = static_cast<int16_t>(std::clamp(std::lround(sum / channels), -32768L, 32767L));
            }
            return a;
        }
        if (size > available) break;
        at += size + (size & 1);  // chunks are padded to even sizes
    }
    return makeError(src + ": no 'data' chunk");
}

std::string wavBytes(const Audio& a) {
    std::string s;
    const uint32_t data = static_cast<uint32_t>(a.samples.size() * 2);
    s.reserve(44 + data);
    s += "RIFF";
    put32(s, 36 + data);
    s += "WAVEfmt ";
    put32(s, 16);
    put16(s, 1);
    put16(s, 1);
    put32(s, static_cast<uint32_t>(a.sampleRate));
    put32(s, static_cast<uint32_t>(a.sampleRate) * 2);
    put16(s, 2);
    put16(s, 16);
    s += "data";
    put32(s, data);
    for (int16_t v : a.samples) put16(s, static_cast<uint16_t>(v));
    return s;
}

}  // namespace labbra
