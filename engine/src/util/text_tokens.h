// Line-oriented text formats (.segs, .pho, .lab, .fap, .csv, .jsonl, .vcv): lines with their
// numbers, white-space separated words and finite numbers. Private to the engine and the fitter.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace labbra::text {

// One UTF-8 character at byte `at`: its code point and length, or why it is not one (a bad lead
// byte, a truncated or broken sequence, an overlong form, a surrogate, past U+10FFFF). The
// problem reads "invalid UTF-8 (...)" and is empty for a valid character.
struct Utf8Char {
    char32_t code = 0;
    size_t length = 0;
    std::string problem;
};
inline Utf8Char decodeUtf8(std::string_view text, size_t at) {
    Utf8Char u;
    const unsigned char b = static_cast<unsigned char>(text[at]);
    const size_t n = b < 0x80 ? 1 : (b & 0xE0) == 0xC0 ? 2 : (b & 0xF0) == 0xE0 ? 3 : (b & 0xF8) == 0xF0 ? 4 : 0;
    if (n == 0) {
        static constexpr char kHex[] = "0123456789ABCDEF";
        u.problem = std::string("invalid UTF-8 (byte 0x") + kHex[b >> 4] + kHex[b & 15] + ")";
        return u;
    }
    if (at + n > text.size()) {
        u.problem = "invalid UTF-8 (truncated character)";
        return u;
    }
    char32_t c = n == 1 ? b : b & (0x7F >> n);
    for (size_t k = 1; k < n; ++k) {
        const unsigned char cb = static_cast<unsigned char>(text[at + k]);
        if ((cb & 0xC0) != 0x80) {
            u.problem = "invalid UTF-8";
            return u;
        }
        c = (c << 6) | (cb & 0x3F);
    }
    static constexpr char32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
    if (c < kMin[n] || c > 0x10FFFF || (c >= 0xD800 && c <= 0xDFFF)) {
        u.problem = "invalid UTF-8";
        return u;
    }
    u.code = c;
    u.length = n;
    return u;
}

// Reads text line by line, counting lines from 1 so errors can name them. A line excludes its '\n'
// and a CR before it (CRLF files); text after the last '\n' is a line too.
//   text::LineReader lines(text);
//   std::string_view line;
//   while (lines.next(line)) { ... lines.number() ... }
class LineReader {
public:
    explicit LineReader(std::string_view text) : rest_(text) {}
    bool next(std::string_view& line) {
        if (rest_.empty()) return false;
        const size_t nl = rest_.find('\n');
        line = rest_.substr(0, nl);
        rest_.remove_prefix(nl == std::string_view::npos ? rest_.size() : nl + 1);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        ++number_;
        return true;
    }
    size_t number() const { return number_; }  // of the line next() returned last

private:
    std::string_view rest_;
    size_t number_ = 0;
};

// The words of one line, split on spaces, tabs and CR (CRLF files).
inline std::vector<std::string_view> words(std::string_view line) {
    std::vector<std::string_view> out;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
        const size_t s = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
        if (i > s) out.push_back(line.substr(s, i - s));
    }
    return out;
}

// The whole token as a finite number (no trailing characters, no inf/nan, at most 64 characters).
inline bool finiteNumber(std::string_view t, double& out) {
    if (t.empty() || t.size() > 64) return false;
    const std::string s(t);
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return end == s.c_str() + s.size() && std::isfinite(out);
}

}  // namespace labbra::text
