// Line-oriented text formats (.segs, .pho, .lab, .fap, .csv, .jsonl, .vcv): lines with their
// numbers, white-space separated words and finite numbers. Private to the engine and the fitter.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace labbra::text {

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
