// The VCV recording format: a reader with errors naming the file and line, and a writer.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "labbra/fitting/fitting.h"
#include "util/text_tokens.h"

namespace labbra::fit {
namespace {

std::vector<std::string> tokens(std::string_view line) {
    std::vector<std::string> out;
    std::string cur;
    for (char ch : line) {
        if (ch == ' ' || ch == '\t' || ch == '\r' || ch == ',') {
            if (!cur.empty()) out.push_back(std::move(cur)), cur.clear();
        } else {
            cur.push_back(ch);
        }
    }
    if (!cur.empty()) out.push_back(std::move(cur));
    return out;
}

bool toDouble(const std::string& s, double& v) {
    char* end = nullptr;
    v = std::strtod(s.c_str(), &end);
    return !s.empty() && end == s.c_str() + s.size() && std::isfinite(v);
}

}  // namespace

Result<VcvItem> parseVcvRecording(std::string_view text, std::string_view source) {
    VcvItem item;
    size_t lineNo = 0;
    bool sawFormat = false, sawItem = false;
    std::vector<Articulator> columns;
    Repetition* rep = nullptr;
    auto err = [&](const std::string& m) {
        return makeError(std::string(source) + ":" + std::to_string(lineNo) + ": " + m);
    };
    auto finishRepetition = [&]() -> Status {
        if (!rep) return {};
        if (rep->timeS.size() < 9)
            return err("repetition " + std::to_string(item.repetitions.size()) + " has fewer than 9 samples");
        const Segmentation& s = rep->segmentation;
        if (s.v1Start < rep->timeS.front() || s.v2End > rep->timeS.back())
            return err("the segmentation of repetition " + std::to_string(item.repetitions.size()) +
                       " lies outside its samples");
        return {};
    };
    text::LineReader lines(text);
    std::string_view line;
    while (lines.next(line)) {
        lineNo = lines.number();
        const auto t = tokens(line);
        if (t.empty() || t[0][0] == '#') continue;
        if (!sawFormat) {
            if (t.size() != 2 || t[0] != "labbra-vcv" || t[1] != "1") return err("expected 'labbra-vcv 1'");
            sawFormat = true;
            continue;
        }
        if (t[0] == "item") {
            if (sawItem) return err("a second 'item' line");
            if (t.size() < 10) return err("expected 'item NAME v1 V c C v2 V rate_hz HZ [synthetic]'");
            if (t[2] != "v1" || t[4] != "c" || t[6] != "v2" || t[8] != "rate_hz")
                return err("expected 'item NAME v1 V c C v2 V rate_hz HZ'");
            item.name = t[1];
            item.v1 = t[3];
            item.c = t[5];
            item.v2 = t[7];
            if (!toDouble(t[9], item.rateHz) || item.rateHz < 10 || item.rateHz > 10000)
                return err("rate_hz must be a number in [10, 10000]");
            item.synthetic = t.size() > 10 && t[10] == "synthetic";
            sawItem = true;
            continue;
        }
        if (!sawItem) return err("expected the 'item' line first");
        if (t[0] == "repetition") {
            if (auto st = finishRepetition(); !st) return st.error();
            if (t.size() != 9 || t[2] != "segmentation")
                return err("expected 'repetition N segmentation V1S V1E CS CE V2S V2E'");
            double v[6];
            for (int k = 0; k < 6; ++k)
                if (!toDouble(t[3 + k], v[k])) return err("segmentation value '" + t[3 + k] + "' is not a number");
            for (int k = 1; k < 6; ++k)
                if (v[k] < v[k - 1])
                    return err("segmentation times must not decrease (V1 start <= V1 end <= C start ...)");
            if (!(v[1] > v[0] && v[3] > v[2] && v[5] > v[4])) return err("every segment must have a positive duration");
            item.repetitions.emplace_back();
            rep = &item.repetitions.back();
            rep->segmentation = {v[0], v[1], v[2], v[3], v[4], v[5]};
            columns.clear();
            continue;
        }
        if (t[0] == "columns") {
            if (!rep) return err("'columns' before any 'repetition'");
            if (t.size() < 2 || t[1] != "time_s") return err("the first column must be time_s");
            columns.clear();
            for (size_t k = 2; k < t.size(); ++k) {
                Articulator a;
                if (!parseArticulator(t[k], a)) return err("unknown column '" + t[k] + "' (LH LW UP LP UL LL JAW)");
                for (Articulator b : columns)
                    if (b == a) return err("column " + t[k] + " given twice");
                columns.push_back(a);
            }
            for (Articulator need : {Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP}) {
                bool found = false;
                for (Articulator b : columns) found = found || b == need;
                if (!found) return err("missing column " + std::string(toString(need)));
            }
            continue;
        }
        // A sample line.
        if (!rep || columns.empty()) return err("a sample line before 'repetition' and 'columns'");
        if (t.size() != columns.size() + 1)
            return err("expected " + std::to_string(columns.size() + 1) + " values, found " + std::to_string(t.size()));
        double time = 0;
        if (!toDouble(t[0], time)) return err("time '" + t[0] + "' is not a number");
        if (!rep->timeS.empty() && !(time > rep->timeS.back())) return err("time must increase (" + t[0] + ")");
        rep->timeS.push_back(time);
        for (size_t k = 0; k < columns.size(); ++k) {
            double v = 0;
            if (!toDouble(t[k + 1], v) || std::fabs(v) > 200)
                return err(std::string(toString(columns[k])) + " value '" + t[k + 1] +
                           "' is not a number of millimetres");
            rep->mm[static_cast<size_t>(columns[k])].push_back(static_cast<float>(v));
        }
    }
    if (!sawFormat) return makeError(std::string(source) + ": empty file (expected 'labbra-vcv 1')");
    if (!sawItem) return makeError(std::string(source) + ": no 'item' line");
    if (auto st = finishRepetition(); !st) return st.error();
    if (item.repetitions.empty()) return makeError(std::string(source) + ": no repetitions");
    return item;
}

std::string writeVcvRecording(const VcvItem& item) {
    std::ostringstream out;
    out.precision(6);
    out << "# "
        << (item.synthetic ? "SYNTHETIC data generated by labbra (fitting/src/synthetic.cpp), not a recording"
                           : "recorded VCV data")
        << "\nlabbra-vcv 1\n";
    out << "item " << item.name << " v1 " << item.v1 << " c " << item.c << " v2 " << item.v2 << " rate_hz "
        << item.rateHz << (item.synthetic ? " synthetic" : "") << "\n";
    for (size_t r = 0; r < item.repetitions.size(); ++r) {
        const Repetition& rep = item.repetitions[r];
        const Segmentation& s = rep.segmentation;
        out << "repetition " << r + 1 << " segmentation " << s.v1Start << " " << s.v1End << " " << s.cStart << " "
            << s.cEnd << " " << s.v2Start << " " << s.v2End << "\ncolumns time_s";
        for (Articulator a : kArticulators)
            if (rep.has(a)) out << " " << toString(a);
        out << "\n";
        for (size_t i = 0; i < rep.timeS.size(); ++i) {
            out << rep.timeS[i];
            for (Articulator a : kArticulators)
                if (rep.has(a)) out << " " << rep.mm[static_cast<size_t>(a)][i];
            out << "\n";
        }
    }
    return out.str();
}

}  // namespace labbra::fit

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace labbra::fit {

Result<std::vector<VcvItem>> loadCorpus(const std::string& directory) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::is_directory(directory, ec)) return makeError(directory + ": not a directory");
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(directory, ec))
        if (e.path().extension() == ".vcv") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) return makeError(directory + ": no .vcv recordings");
    std::vector<VcvItem> items;
    for (const auto& f : files) {
        std::ifstream in(f, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        auto item = parseVcvRecording(ss.str(), f.string());
        if (!item) return item.error();
        items.push_back(std::move(item.value()));
    }
    return items;
}

}  // namespace labbra::fit
