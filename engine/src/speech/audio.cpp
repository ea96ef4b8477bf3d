// 16-bit PCM RIFF/WAVE audio in and out (speech.h).
#include <cstdint>
#include <string>

#include "labbra/speech/speech.h"

namespace labbra {

namespace {
uint32_t le32(std::string_view b, size_t at) {
    return uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8 | uint32_t(uint8_t(b[at + 2])) << 16 |
           uint32_t(uint8_t(b[at + 3])) << 24;
}
uint16_t le16(std::string_view b, size_t at) { return uint16_t(uint8_t(b[at]) | uint8_t(b[at + 1]) << 8); }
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
            if (format != 1 || bits != 16)
                return makeError(src + ": only 16-bit PCM WAV is supported (format " + std::to_string(format) + ", " +
                                 std::to_string(bits) + " bits)");
            if (channels < 1 || channels > 16)
                return makeError(src + ": " + std::to_string(channels) + " channels is not supported");
            if (rate < 1000 || rate > 384000)
                return makeError(src + ": sample rate " + std::to_string(rate) + " Hz is out of range");
            // A truncated data chunk (a recorder killed mid-write) keeps the samples present.
            const size_t bytes = std::min<size_t>(size, available);
            const size_t frames = bytes / (2 * size_t(channels));
            Audio a;
            a.sampleRate = static_cast<int>(rate);
            a.samples.resize(frames);
            for (size_t f = 0; f < frames; ++f) {
                int sum = 0;
                for (int c = 0; c < channels; ++c) sum += int16_t(le16(b, at + 2 * (f * size_t(channels) + size_t(c))));
                a.samples[f] = static_cast<int16_t>(sum / channels);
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
