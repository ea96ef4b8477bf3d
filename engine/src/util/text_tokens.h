// Tokens of line-oriented text formats (.segs, .pho, .lab, .fap): white-space separated words and
// finite numbers. Private to the engine.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace labbra::text {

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
