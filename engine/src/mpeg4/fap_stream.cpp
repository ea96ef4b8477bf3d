#include "labbra/mpeg4/fap_stream.h"

#include "util/text_tokens.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace labbra {

FapStream makeFapStream(const std::vector<FapFrame>& frames, double fps, std::string name) {
    FapStream s;
    s.fps = fps;
    s.name = std::move(name);
    std::bitset<kFapCount> mask;
    for (const FapFrame& f : frames)
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
            if (std::lround(f[n]) != 0) mask.set(static_cast<size_t>(n - 1));
    for (size_t i = 0; i < frames.size(); ++i) {
        FapStreamFrame out;
        out.number = static_cast<int>(i);
        out.mask = mask;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
            if (mask.test(static_cast<size_t>(n - 1))) out.values[n] = static_cast<float>(std::lround(frames[i][n]));
        s.frames.push_back(out);
    }
    return s;
}

std::string writeFapStream(const FapStream& s) {
    std::string out = "# MPEG-4 FAP stream written by labbra\n";
    std::string name = s.name.empty() ? "labbra" : s.name;
    for (char& c : name)
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r') c = '_';
    char header[256];
    std::snprintf(header, sizeof header, "%s %s %g %zu\n", s.version.c_str(), name.c_str(), s.fps, s.frames.size());
    out += header;
    for (const FapStreamFrame& f : s.frames) {
        for (int n = 1; n <= kFapCount; ++n) {
            out += f.mask.test(static_cast<size_t>(n - 1)) ? '1' : '0';
            out += n == kFapCount ? '\n' : ' ';
        }
        out += std::to_string(f.number);
        if (f.mask.test(0))
            for (int v : f.viseme) out += " " + std::to_string(v);
        if (f.mask.test(1))
            for (int v : f.expression) out += " " + std::to_string(v);
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
            if (f.mask.test(static_cast<size_t>(n - 1))) out += " " + std::to_string(std::lround(f.values[n]));
        out += '\n';
    }
    return out;
}

namespace {

struct Line {
    size_t number;
    std::vector<std::string_view> tokens;
};

bool parseNumber(std::string_view t, double& v) { return text::finiteNumber(t, v); }

}  // namespace

Result<FapStream> parseFapStream(std::string_view text, std::string_view source) {
    std::vector<Line> lines;
    text::LineReader reader(text);
    std::string_view lineText;
    while (reader.next(lineText)) {
        Line l{reader.number(), text::words(lineText)};
        if (l.tokens.empty() || l.tokens.front().front() == '#') continue;
        lines.push_back(std::move(l));
    }
    auto fail = [&](size_t line, const std::string& m) {
        return makeError(std::string(source) + ":" + std::to_string(line) + ": " + m);
    };
    if (lines.empty())
        return makeError(std::string(source) + ": empty FAP file (expected the header 'version name fps nframes')");
    const Line& h = lines[0];
    // The name may contain spaces (real writers put file names there: "2.1 AU Interpolation_1270.fap
    // 25 1"): it is everything between the version and the last two numbers.
    if (h.tokens.size() < 4) return fail(h.number, "expected the header 'version name fps nframes'");
    const std::string_view firstNameWord = h.tokens[1], lastNameWord = h.tokens[h.tokens.size() - 3];
    const std::string_view name(firstNameWord.data(),
                                size_t(lastNameWord.data() + lastNameWord.size() - firstNameWord.data()));
    const std::string_view fpsToken = h.tokens[h.tokens.size() - 2], countToken = h.tokens.back();
    FapStream s;
    double version, fps, count;
    if (!parseNumber(h.tokens[0], version))
        return fail(h.number, "version '" + std::string(h.tokens[0]) + "' is not a number");
    s.version = std::string(h.tokens[0]);
    s.name = std::string(name);
    if (!parseNumber(fpsToken, fps) || !(fps > 0 && fps <= 1000))
        return fail(h.number, "fps must be a number in (0, 1000]");
    s.fps = fps;
    if (!parseNumber(countToken, count) || count < 0 || count != std::floor(count) || count > 1e8)
        return fail(h.number, "nframes must be a whole number");
    const size_t frames = static_cast<size_t>(count);
    if ((lines.size() - 1) % 2 != 0) return fail(lines.back().number, "a mask line without its value line");
    if ((lines.size() - 1) / 2 != frames)
        return fail(h.number, "the header says " + std::to_string(frames) + " frames, the file has " +
                                  std::to_string((lines.size() - 1) / 2));
    s.frames.reserve(frames);
    for (size_t k = 1; k < lines.size(); k += 2) {
        const Line& m = lines[k];
        const Line& v = lines[k + 1];
        FapStreamFrame f;
        // A robust reader takes the mask to the end of its line and uses the first 68 flags
        // (Greta writes 69).
        if (m.tokens.size() < size_t(kFapCount))
            return fail(m.number, "a mask line needs 68 flags, found " + std::to_string(m.tokens.size()));
        for (size_t n = 0; n < m.tokens.size(); ++n) {
            if (m.tokens[n] != "0" && m.tokens[n] != "1")
                return fail(m.number, "mask flag " + std::to_string(n + 1) + " must be 0 or 1");
            if (n < size_t(kFapCount) && m.tokens[n] == "1") f.mask.set(n);
        }
        size_t expected = 1 + (f.mask.test(0) ? 4 : 0) + (f.mask.test(1) ? 6 : 0);
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) expected += f.mask.test(static_cast<size_t>(n - 1));
        if (v.tokens.size() != expected)
            return fail(v.number, "expected " + std::to_string(expected) +
                                      " values (the frame number and one per masked FAP), found " +
                                      std::to_string(v.tokens.size()));
        double d;
        if (!parseNumber(v.tokens[0], d) || d < 0 || d != std::floor(d) || d > 1e9)
            return fail(v.number, "the frame number must be a whole number");
        f.number = static_cast<int>(d);
        if (!s.frames.empty() && f.number <= s.frames.back().number)
            return fail(v.number, "frame number " + std::to_string(f.number) + " does not follow " +
                                      std::to_string(s.frames.back().number));
        size_t at = 1;
        auto integer = [&](int& out, const char* what) -> Status {
            double x;
            if (!parseNumber(v.tokens[at], x) || x != std::floor(x) || std::fabs(x) > 1e6)
                return fail(v.number,
                            std::string(what) + " value '" + std::string(v.tokens[at]) + "' must be an integer");
            out = static_cast<int>(x);
            ++at;
            return {};
        };
        if (f.mask.test(0))
            for (int& x : f.viseme)
                if (auto st = integer(x, "viseme (FAP 1)"); !st) return st.error();
        if (f.mask.test(1))
            for (int& x : f.expression)
                if (auto st = integer(x, "expression (FAP 2)"); !st) return st.error();
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
            if (!f.mask.test(static_cast<size_t>(n - 1))) continue;
            double x;
            if (!parseNumber(v.tokens[at], x) || std::fabs(x) > kMaxFapMagnitude)
                return fail(v.number, std::string(fapInfo(n).name) + " (FAP " + std::to_string(n) + ") value '" +
                                          std::string(v.tokens[at]) + "' is not a number of FAP units");
            f.values[n] = static_cast<float>(x);
            ++at;
        }
        s.frames.push_back(f);
    }
    return s;
}

}  // namespace labbra
