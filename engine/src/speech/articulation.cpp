#include "labbra/speech/articulation.h"

#include <charconv>
#include <cmath>
#include <string>

#include "embedded_data.h"
#include "util/text_tokens.h"

namespace labbra {

std::string_view toString(Articulator a) {
    static constexpr std::string_view names[] = {"LH", "LW", "UP", "LP", "UL", "LL", "JAW"};
    return names[static_cast<size_t>(a)];
}

bool parseArticulator(std::string_view name, Articulator& out) {
    for (Articulator a : kArticulators)
        if (toString(a) == name) {
            out = a;
            return true;
        }
    return false;
}

namespace {
std::vector<std::string_view> splitFields(std::string_view line, size_t maxFields) {
    std::vector<std::string_view> out;
    while (out.size() + 1 < maxFields) {
        const size_t comma = line.find(',');
        if (comma == std::string_view::npos) break;
        out.push_back(line.substr(0, comma));
        line.remove_prefix(comma + 1);
    }
    out.push_back(line);  // the last field is the rest of the line (provenance may hold commas)
    return out;
}
}  // namespace

Result<std::vector<PhoneTarget>> parsePhoneTargets(std::string_view csv, std::string_view source) {
    std::vector<PhoneTarget> out;
    bool header = false;
    // The current header, with the jaw's targets, and the one before them (a table without any).
    static constexpr std::string_view kHeader =
        "phone,ipa,kind,stressed,LH,UL,LL,LW,UP,LP,JAW,apex_fraction,incisors_mm,provenance";
    static constexpr std::string_view kHeaderWithoutJaw =
        "phone,ipa,kind,stressed,LH,UL,LL,LW,UP,LP,JAW,apex_fraction,provenance";
    size_t fields = 14;
    text::LineReader lines(csv);
    std::string_view line;
    while (lines.next(line)) {
        const size_t lineNo = lines.number();
        if (line.empty() || line.front() == '#') continue;
        auto where = [&] { return std::string(source) + ":" + std::to_string(lineNo) + ": "; };
        if (!header) {
            if (line == kHeaderWithoutJaw)
                fields = 13;
            else if (line != kHeader)
                return makeError(where() + "expected the header '" + std::string(kHeader) +
                                 "' (or, without the jaw, '" + std::string(kHeaderWithoutJaw) + "')");
            header = true;
            continue;
        }
        const auto f = splitFields(line, fields);
        if (f.size() != fields)
            return makeError(where() + "expected " + std::to_string(fields) + " fields, found " +
                             std::to_string(f.size()));
        PhoneTarget t;
        t.phone = std::string(f[0]);
        t.ipa = std::string(f[1]);
        if (t.phone.empty()) return makeError(where() + "empty phone name");
        if (f[2] == "vowel")
            t.kind = PhoneKind::Vowel;
        else if (f[2] == "consonant")
            t.kind = PhoneKind::Consonant;
        else if (f[2] == "glide")
            t.kind = PhoneKind::Glide;
        else
            return makeError(where() + "kind must be vowel, consonant or glide");
        if (f[3] != "0" && f[3] != "1") return makeError(where() + "stressed must be 0 or 1");
        t.stressed = f[3] == "1";
        auto number = [&](std::string_view text, const char* field, float& value) -> Status {
            const std::string s(text);
            char* end = nullptr;
            const double d = std::strtod(s.c_str(), &end);
            if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(d) || std::fabs(d) > 200.0)
                return makeError(where() + field + ": '" + s + "' is not a number of millimetres");
            value = static_cast<float>(d);
            return {};
        };
        static constexpr const char* columns[] = {"LH", "UL", "LL", "LW", "UP", "LP", "JAW"};
        static constexpr Articulator order[] = {Articulator::LH, Articulator::UL, Articulator::LL, Articulator::LW,
                                                Articulator::UP, Articulator::LP, Articulator::JAW};
        for (int k = 0; k < 7; ++k)
            if (auto st = number(f[4 + k], columns[k], t.target[order[k]]); !st) return st.error();
        if (auto st = number(f[11], "apex_fraction", t.apexFraction); !st) return st.error();
        if (!(t.apexFraction >= 0.f && t.apexFraction <= 1.f))
            return makeError(where() + "apex_fraction must be in [0, 1]");
        if (std::fabs(t.target[Articulator::LH] - t.target[Articulator::UL] - t.target[Articulator::LL]) > 0.01f)
            return makeError(where() + "LH must equal UL + LL");
        if (fields == 14 && !f[12].empty()) {
            float incisors = 0.f;
            if (auto st = number(f[12], "incisors_mm", incisors); !st) return st.error();
            if (!(incisors >= 0.f && incisors <= 30.f))
                return makeError(where() + "incisors_mm must be in [0, 30] (or empty)");
            if (t.kind != PhoneKind::Consonant) return makeError(where() + "incisors_mm is for consonants only");
            t.incisorsMm = incisors;
        }
        t.provenance = std::string(f[fields - 1]);
        for (const auto& other : out)
            if (other.phone == t.phone) return makeError(where() + "phone '" + t.phone + "' appears twice");
        out.push_back(std::move(t));
    }
    if (!header) return makeError(std::string(source) + ": no header line");
    if (out.empty()) return makeError(std::string(source) + ": no phones");
    return out;
}

Result<std::vector<PhoneTarget>> italianTargets() {
    return parsePhoneTargets(embedded::italian_targets_csv(), "engine/data/italian/targets.csv");
}

JawTarget jawTargetOf(const PhoneTarget& row) {
    if (!row.incisorsMm) return {};
    return {1.f, *row.incisorsMm};
}

const PhoneTarget* findTarget(const std::vector<PhoneTarget>& table, std::string_view phone) {
    for (const auto& t : table)
        if (t.phone == phone) return &t;
    return nullptr;
}

}  // namespace labbra
