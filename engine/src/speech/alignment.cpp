// The Italian phone set and the readers of phone alignments (Festival .segs, MBROLA .pho, HTK .lab,
// Praat TextGrid). Every reader reports the source and the line of the first problem.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "labbra/speech/speech.h"
#include "util/text_tokens.h"

namespace labbra {

namespace {

constexpr PhoneClass V = PhoneClass::Vowel, G = PhoneClass::Glide, C = PhoneClass::Consonant;
constexpr LipPlace None = LipPlace::None, Bil = LipPlace::Bilabial, Lab = LipPlace::Labiodental,
                   Post = LipPlace::Postalveolar, Oth = LipPlace::Other;
constexpr TonguePlace Free = TonguePlace::Free, Low = TonguePlace::Low, Api = TonguePlace::Apical,
                      Sib = TonguePlace::Sibilant, Post_ = TonguePlace::Postalveolar, Pal = TonguePlace::Palatal,
                      Vel = TonguePlace::Velar;

// Festival's italian_phoneset.scm, with the row of targets.csv that gives each phone its lips.
// Unstressed E and O (almost never emitted) take the close vowels' unstressed rows; Z (never
// emitted) takes dZ's; S J L are the table's SS JJ LL.
constexpr std::array<PhoneInfo, 41> kPhones = {{
    {"#", "", PhoneClass::Pause, None, false, "", Low},
    {"a", "a", V, None, false, "a", Low},
    {"a1", "ˈa", V, None, true, "a1", Low},
    {"e", "e", V, None, false, "e", Low},
    {"e1", "ˈe", V, None, true, "e1", Low},
    {"E", "ɛ", V, None, false, "e", Low},
    {"E1", "ˈɛ", V, None, true, "E1", Low},
    {"i", "i", V, None, false, "i", Low},
    {"i1", "ˈi", V, None, true, "i1", Low},
    {"o", "o", V, None, false, "o", Low},
    {"o1", "ˈo", V, None, true, "o1", Low},
    {"O", "ɔ", V, None, false, "o", Low},
    {"O1", "ˈɔ", V, None, true, "O1", Low},
    {"u", "u", V, None, false, "u", Low},
    {"u1", "ˈu", V, None, true, "u1", Low},
    {"j", "j", G, None, false, "j", Pal},
    {"w", "w", G, Oth, false, "w", Vel},
    {"p", "p", C, Bil, false, "p", Free},
    {"b", "b", C, Bil, false, "b", Free},
    {"m", "m", C, Bil, false, "m", Free},
    {"f", "f", C, Lab, false, "f", Free},
    {"v", "v", C, Lab, false, "v", Free},
    {"nf", "ɱ", C, Lab, false, "nf", Free},
    {"t", "t", C, Oth, false, "t", Api},
    {"d", "d", C, Oth, false, "d", Api},
    {"k", "k", C, Oth, false, "k", Vel},
    {"g", "ɡ", C, Oth, false, "g", Vel},
    {"s", "s", C, Oth, false, "s", Sib},
    {"z", "z", C, Oth, false, "z", Sib},
    {"S", "ʃ", C, Post, false, "SS", Post_},
    {"Z", "ʒ", C, Post, false, "dZ", Post_},
    {"ts", "ts", C, Oth, false, "ts", Sib},
    {"dz", "dz", C, Oth, false, "dz", Sib},
    {"tS", "tʃ", C, Post, false, "tS", Post_},
    {"dZ", "dʒ", C, Post, false, "dZ", Post_},
    {"n", "n", C, Oth, false, "n", Api},
    {"J", "ɲ", C, Oth, false, "JJ", Pal},
    {"ng", "ŋ", C, Oth, false, "ng", Vel},
    {"l", "l", C, Oth, false, "l", Api},
    {"L", "ʎ", C, Oth, false, "LL", Pal},
    {"r", "r", C, Oth, false, "r", Api},
}};

bool isPauseName(std::string_view n) {
    static constexpr std::string_view names[] = {"#",   "_",    "sil", "SIL",   "sp", "SP", "pau",
                                                 "PAU", "<p:>", "<p>", "<sil>", "h#", "",   "silence"};
    return std::find(std::begin(names), std::end(names), n) != std::end(names);
}

// Removes every occurrence of `what` from s; true when one was found.
bool strip(std::string& s, std::string_view what) {
    bool found = false;
    for (size_t at; (at = s.find(what)) != std::string::npos;) {
        s.erase(at, what.size());
        found = true;
    }
    return found;
}

std::string trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return std::string(s);
}

}  // namespace

std::span<const PhoneInfo> italianPhones() { return kPhones; }

const PhoneInfo* findPhone(std::string_view name) {
    for (const PhoneInfo& p : kPhones)
        if (p.festival == name) return &p;
    return nullptr;
}

std::optional<CanonicalPhone> canonicalPhone(std::string_view raw) {
    std::string n = trim(raw);
    if (isPauseName(n)) return CanonicalPhone{findPhone("#"), false};
    if (const PhoneInfo* p = findPhone(n)) return CanonicalPhone{p, false};
    CanonicalPhone out;
    bool stressed = strip(n, "ˈ") || strip(n, "\"") || strip(n, "'");
    strip(n, "ˌ");  // secondary stress: the vowel stays unstressed
    strip(n, "%");
    out.long_ = strip(n, "ː") || strip(n, ":");
    strip(n, "\u0361");  // IPA tie bars (t͡s) and X-SAMPA's "_" tie (t_S)
    strip(n, "\u035C");
    strip(n, "_");
    if (n.size() >= 2 && n.back() == '1' && n != "1") {
        stressed = true;
        n.pop_back();
    }
    // IPA and SAMPA spellings that differ from Festival's.
    static constexpr std::pair<std::string_view, std::string_view> aliases[] = {
        {"ɛ", "E"},  {"ɔ", "O"},  {"ʃ", "S"},  {"ʒ", "Z"}, {"tʃ", "tS"}, {"ʧ", "tS"}, {"dʒ", "dZ"},
        {"ʤ", "dZ"}, {"ʦ", "ts"}, {"ʣ", "dz"}, {"ɲ", "J"}, {"ŋ", "ng"},  {"N", "ng"}, {"ɱ", "nf"},
        {"F", "nf"}, {"ʎ", "L"},  {"ɡ", "g"},  {"ɾ", "r"}, {"tS", "tS"}, {"dZ", "dZ"}};
    for (const auto& [from, to] : aliases)
        if (n == from) {
            n = std::string(to);
            break;
        }
    const PhoneInfo* base = findPhone(n);
    if (!base || base->phoneClass == PhoneClass::Pause) return std::nullopt;
    if (stressed && base->phoneClass != PhoneClass::Vowel) return std::nullopt;  // stress belongs to vowels
    if (stressed && !base->stressed) base = findPhone(n + "1");
    if (!base) return std::nullopt;
    out.info = base;
    return out;
}

std::optional<AlignmentFormat> alignmentFormatFromPath(std::string_view path) {
    auto ends = [&](std::string_view e) {
        if (path.size() < e.size()) return false;
        for (size_t i = 0; i < e.size(); ++i)
            if (std::tolower(static_cast<unsigned char>(path[path.size() - e.size() + i])) != e[i]) return false;
        return true;
    };
    if (ends(".segs")) return AlignmentFormat::FestivalSegs;
    if (ends(".pho")) return AlignmentFormat::MbrolaPho;
    if (ends(".lab") || ends(".rec")) return AlignmentFormat::HtkLab;
    if (ends(".textgrid")) return AlignmentFormat::TextGrid;
    return std::nullopt;
}

namespace {

struct ParseError {
    size_t line;
    std::string message;
};

using text::words;
bool toDouble(std::string_view t, double& out) { return text::finiteNumber(t, out); }

// A time in seconds within a sane range (a day): catches unit mix-ups and overflow alike.
double seconds(std::string_view t, size_t line, const char* what) {
    double v;
    if (!toDouble(t, v)) throw ParseError{line, std::string(what) + " '" + std::string(t) + "' is not a number"};
    if (v < 0 || v > 86400.0)
        throw ParseError{line, std::string(what) + " " + std::string(t) + " is out of range (0 to 86400 s)"};
    return v;
}

std::string phoneOf(std::string_view name, size_t line) {
    auto c = canonicalPhone(name);
    if (!c)
        throw ParseError{line, "unknown phone '" + std::string(name) +
                                   "' (expected an Italian phone in Festival, SAMPA or IPA names, or a pause)"};
    return std::string(c->info->festival);
}

void addPhone(Alignment& a, std::string phone, double start, double end, size_t line) {
    if (!(end > start)) throw ParseError{line, "the segment ends before it starts"};
    if (!a.phones.empty() && start < a.phones.back().endS - 1e-6)
        throw ParseError{line, "the segment starts before the previous one ends"};
    if (!a.phones.empty() && start > a.phones.back().endS + 1e-6)
        a.phones.push_back({"#", a.phones.back().endS, start});
    if (a.phones.empty() && start > 1e-6) a.phones.push_back({"#", 0.0, start});
    a.phones.push_back({std::move(phone), start, end});
}

template <class F>
void forEachLine(std::string_view text, F&& f) {
    text::LineReader lines(text);
    std::string_view line;
    while (lines.next(line)) f(line, lines.number());
}

Alignment parseSegs(std::string_view text) {
    Alignment a;
    bool header = false;
    double previousEnd = 0.0;
    forEachLine(text, [&](std::string_view line, size_t n) {
        const auto w = words(line);
        if (w.empty()) return;
        if (!header) {
            if (w.size() != 1 || w[0] != "#") throw ParseError{n, "expected the header line '#'"};
            header = true;
            return;
        }
        if (w.size() != 3) throw ParseError{n, "expected 'END_S 100 PHONE'"};
        const double end = seconds(w[0], n, "end time");
        addPhone(a, phoneOf(w[2], n), previousEnd, end, n);
        previousEnd = end;
    });
    if (!header) throw ParseError{1, "empty file (expected the header line '#')"};
    return a;
}

Alignment parsePho(std::string_view text) {
    Alignment a;
    double t = 0.0;
    forEachLine(text, [&](std::string_view line, size_t n) {
        if (const size_t c = line.find(';'); c != std::string_view::npos) line = line.substr(0, c);
        const auto w = words(line);
        if (w.empty()) return;
        if (w.size() < 2 || w.size() % 2 != 0) throw ParseError{n, "expected 'PHONE DURATION_MS [POSITION PITCH]...'"};
        double ms;
        if (!toDouble(w[1], ms) || ms <= 0 || ms > 60000)
            throw ParseError{n, "duration '" + std::string(w[1]) + "' is not a positive number of milliseconds"};
        for (size_t k = 2; k < w.size(); k += 2) {
            double pos, hz;
            if (!toDouble(w[k], pos) || !toDouble(w[k + 1], hz) || pos < 0 || pos > 100 || hz <= 0)
                throw ParseError{n, "pitch point '" + std::string(w[k]) + " " + std::string(w[k + 1]) +
                                        "' is not 'POSITION_PERCENT PITCH_HZ'"};
        }
        addPhone(a, phoneOf(w[0], n), t, t + ms / 1000.0, n);
        t += ms / 1000.0;
        if (t > 86400.0) throw ParseError{n, "the utterance is longer than a day"};
    });
    return a;
}

Alignment parseLab(std::string_view text) {
    Alignment a;
    forEachLine(text, [&](std::string_view line, size_t n) {
        const auto w = words(line);
        if (w.empty() || w[0] == "." || w[0].front() == '#') return;  // ".": HTK's end of a label list
        if (w.size() < 3) throw ParseError{n, "expected 'START END LABEL'"};
        // HTK writes integers in 100 ns units; Wavesurfer/Audacity-style labels write seconds.
        const bool htkUnits =
            w[0].find_first_of(".eE") == std::string_view::npos && w[1].find_first_of(".eE") == std::string_view::npos;
        double s = 0, e = 0;
        if (htkUnits) {
            if (!toDouble(w[0], s) || !toDouble(w[1], e)) throw ParseError{n, "start and end must be numbers"};
            s *= 1e-7;
            e *= 1e-7;
            if (s < 0 || e > 86400.0) throw ParseError{n, "time out of range"};
        } else {
            s = seconds(w[0], n, "start time");
            e = seconds(w[1], n, "end time");
        }
        addPhone(a, phoneOf(w[2], n), s, e, n);
    });
    return a;
}

// ---- Praat TextGrid: the value tokens of either text format, with their lines ----
struct Token {
    enum Kind { Number, String } kind;
    std::string text;
    double number = 0;
    size_t line = 0;
};

std::vector<Token> textGridTokens(std::string_view text) {
    std::vector<Token> out;
    size_t line = 1, i = 0;
    if (text.starts_with("\xEF\xBB\xBF")) i = 3;  // UTF-8 byte order mark
    while (i < text.size()) {
        const char c = text[i];
        if (c == '\n') {
            ++line;
            ++i;
            continue;
        }
        if (c == ' ' || c == '\t' || c == '\r') {
            ++i;
            continue;
        }
        if (c == '!') {  // comment to the end of the line (short format)
            while (i < text.size() && text[i] != '\n') ++i;
            continue;
        }
        if (c == '"') {
            Token t{Token::String, "", 0, line};
            ++i;
            for (;;) {
                if (i >= text.size()) throw ParseError{t.line, "unterminated string"};
                if (text[i] == '"') {
                    if (i + 1 < text.size() && text[i + 1] == '"') {
                        t.text += '"';
                        i += 2;
                        continue;
                    }
                    ++i;
                    break;
                }
                if (text[i] == '\n') ++line;
                t.text += text[i++];
            }
            out.push_back(std::move(t));
            continue;
        }
        if (c == '[') {  // "item [1]:", "intervals [2]:"
            while (i < text.size() && text[i] != ']' && text[i] != '\n') ++i;
            if (i < text.size() && text[i] == ']') ++i;
            continue;
        }
        const size_t s = i;
        while (i < text.size() && text[i] != ' ' && text[i] != '\t' && text[i] != '\r' && text[i] != '\n' &&
               text[i] != '"')
            ++i;
        const std::string_view word = text.substr(s, i - s);
        double v;
        if (toDouble(word, v)) out.push_back({Token::Number, std::string(word), v, line});
        // anything else is a label ("xmin", "=", "size", "<exists>", "item", "intervals:"): skipped
    }
    return out;
}

Alignment parseTextGrid(std::string_view text) {
    const std::vector<Token> t = textGridTokens(text);
    size_t k = 0;
    auto lineAt = [&] { return k < t.size() ? t[k].line : (t.empty() ? 1 : t.back().line); };
    auto str = [&](const char* what) -> const std::string& {
        if (k >= t.size() || t[k].kind != Token::String)
            throw ParseError{lineAt(), std::string("expected ") + what + " (a quoted string)"};
        return t[k++].text;
    };
    auto num = [&](const char* what) {
        if (k >= t.size() || t[k].kind != Token::Number)
            throw ParseError{lineAt(), std::string("expected ") + what + " (a number)"};
        return t[k++].number;
    };
    auto count = [&](const char* what) {
        const size_t line = lineAt();
        const double v = num(what);
        if (v < 0 || v > 1e6 || v != std::floor(v))
            throw ParseError{line, std::string(what) + " must be a whole number"};
        return static_cast<size_t>(v);
    };
    if (str("File type") != "ooTextFile")
        throw ParseError{1, "not a Praat text file (File type must be \"ooTextFile\")"};
    if (str("Object class") != "TextGrid") throw ParseError{1, "not a TextGrid (Object class must be \"TextGrid\")"};
    num("xmin");
    num("xmax");
    const size_t tiers = count("the number of tiers");
    struct Interval {
        double s, e;
        std::string text;
        size_t line;
    };
    struct Tier {
        std::string name;
        std::vector<Interval> intervals;
    };
    std::vector<Tier> interval;
    for (size_t n = 0; n < tiers; ++n) {
        const std::string& cls = str("the tier class");
        Tier tier;
        tier.name = str("the tier name");
        num("tier xmin");
        num("tier xmax");
        const size_t items = count("the number of intervals");
        for (size_t j = 0; j < items; ++j) {
            const size_t line = lineAt();
            if (cls == "IntervalTier") {
                const double s = num("interval xmin"), e = num("interval xmax");
                const size_t textLine = lineAt();  // errors about the phone name point at its text
                tier.intervals.push_back({s, e, str("interval text"), textLine});
            } else if (cls == "TextTier") {
                num("point time");
                str("point mark");
            } else {
                throw ParseError{line, "unknown tier class '" + cls + "'"};
            }
        }
        if (cls == "IntervalTier") interval.push_back(std::move(tier));
    }
    if (interval.empty()) throw ParseError{lineAt(), "no interval tier"};
    auto lower = [](std::string s) {
        for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        return s;
    };
    auto findTier = [&](std::initializer_list<const char*> names) -> const Tier* {
        for (const Tier& tier : interval)
            for (const char* n : names)
                if (lower(tier.name) == n) return &tier;
        return nullptr;
    };
    const Tier* phones = findTier({"phones", "phone", "phonemes", "phoneme", "segments", "segment", "mau", "phon"});
    const Tier* wordTier = findTier({"words", "word", "ort", "orthography", "kan"});
    if (!phones) phones = interval.size() > 1 && &interval[0] == wordTier ? &interval[1] : &interval[0];
    Alignment a;
    for (const Interval& iv : phones->intervals) addPhone(a, phoneOf(iv.text, iv.line), iv.s, iv.e, iv.line);
    if (wordTier && wordTier != phones)
        for (const Interval& iv : wordTier->intervals)
            if (!trim(iv.text).empty() && iv.e > iv.s) a.words.push_back({trim(iv.text), iv.s, iv.e});
    return a;
}

}  // namespace

std::string writeTextGrid(const Alignment& a, std::span<const double> phoneConfidence) {
    struct Interval {
        double s, e;
        std::string text;
    };
    const double end = std::max(a.durationS(), a.words.empty() ? 0.0 : a.words.back().endS);
    // Contiguous intervals over [0, end]: the labelled ones, with empty intervals in the gaps.
    auto tier = [&](const auto& segments, auto label) {
        std::vector<Interval> out;
        double t = 0;
        for (const auto& seg : segments) {
            if (seg.endS <= seg.startS) continue;
            if (seg.startS > t + 1e-9) out.push_back({t, seg.startS, ""});
            out.push_back({std::max(t, seg.startS), seg.endS, label(seg)});
            t = seg.endS;
        }
        if (end > t + 1e-9 || out.empty()) out.push_back({t, std::max(end, t + 1e-6), ""});
        return out;
    };
    std::vector<std::pair<std::string, std::vector<Interval>>> tiers;
    tiers.push_back(
        {"phones", tier(a.phones, [](const PhoneSegment& p) { return p.phone == "#" ? std::string() : p.phone; })});
    if (!a.words.empty()) tiers.push_back({"words", tier(a.words, [](const WordSegment& w) { return w.word; })});
    if (!phoneConfidence.empty() && phoneConfidence.size() == a.phones.size()) {
        // The aligner's confidence in each phone (pauses too), on the phones' intervals.
        std::vector<Interval> confidence = tier(a.phones, [&](const PhoneSegment& p) {
            char b[16];
            std::snprintf(b, sizeof b, "%.2f", phoneConfidence[size_t(&p - a.phones.data())]);
            return std::string(b);
        });
        tiers.push_back({"confidence", std::move(confidence)});
    }
    auto quoted = [](const std::string& text) {
        std::string out = "\"";
        for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
        return out + "\"";
    };
    auto number = [](double v) {
        // The shortest decimal that reads back to the same double: times survive a round trip.
        char b[40];
        const auto r = std::to_chars(b, b + sizeof b, v);
        return std::string(b, r.ptr);
    };
    const double xmax = std::max(end, tiers[0].second.back().e);
    std::string out = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = " + number(xmax) +
                      "\ntiers? <exists>\nsize = " + std::to_string(tiers.size()) + "\nitem []:\n";
    for (size_t i = 0; i < tiers.size(); ++i) {
        const auto& [name, intervals] = tiers[i];
        out += "    item [" + std::to_string(i + 1) +
               "]:\n        class = \"IntervalTier\"\n        name = " + quoted(name) +
               "\n        xmin = 0\n        xmax = " + number(intervals.back().e) +
               "\n        intervals: size = " + std::to_string(intervals.size()) + "\n";
        for (size_t j = 0; j < intervals.size(); ++j)
            out += "        intervals [" + std::to_string(j + 1) + "]:\n            xmin = " + number(intervals[j].s) +
                   "\n            xmax = " + number(intervals[j].e) +
                   "\n            text = " + quoted(intervals[j].text) + "\n";
    }
    return out;
}

Result<Alignment> parseAlignment(std::string_view text, std::string_view source, AlignmentFormat format) {
    try {
        Alignment a;
        switch (format) {
            case AlignmentFormat::FestivalSegs: a = parseSegs(text); break;
            case AlignmentFormat::MbrolaPho: a = parsePho(text); break;
            case AlignmentFormat::HtkLab: a = parseLab(text); break;
            case AlignmentFormat::TextGrid: a = parseTextGrid(text); break;
        }
        bool spoken = false;
        for (const PhoneSegment& p : a.phones) spoken = spoken || p.phone != "#";
        if (!spoken) return makeError(std::string(source) + ": no phones (only pauses or nothing)");
        return a;
    } catch (const ParseError& e) {
        return makeError(std::string(source) + ":" + std::to_string(e.line) + ": " + e.message);
    }
}

}  // namespace labbra
