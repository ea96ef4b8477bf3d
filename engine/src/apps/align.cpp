// `labbra align` and `labbra evaluate alignment` (align.h).
#include "labbra/apps/align.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numeric>

#include <nlohmann/json.hpp>

#include "labbra/speech/espeak.h"
#include "labbra/util/files.h"
#include "util/options.h"
#include "util/random.h"

namespace labbra {

namespace fs = std::filesystem;

// ---- labbra align ----

bool AlignOptions::isValid(std::string* why) const {
    if (recordingPath.empty()) return invalid(why, "the recording (REC.wav) is required");
    if (text.empty()) return invalid(why, "the transcript is required (the text, or --text-file)");
    if (textGridPath.empty()) return invalid(why, "an output is required (--textgrid OUT.TextGrid)");
    return festival.isValid(why) && aligner.isValid(why);
}

std::string AlignSummary::briefReport() const {
    int phones = 0;
    for (const PhoneSegment& p : alignment.phones) phones += p.phone != "#";
    char line[320];
    std::snprintf(line, sizeof line,
                  "aligned %d phones and %zu words over %.2f s of audio in %.1f s: match %.2f, %d phones unsure "
                  "(Festival's rate x%.2f, its voice heard through a x%.2f filter-bank warp)\n",
                  phones, alignment.words.size(), audioS, wallS, match, unsurePhones, durationStretch, frequencyWarp);
    std::string out = line;
    for (const std::string& f : written) out += "wrote " + f + "\n";
    return out;
}

Result<AlignedRecording> readAndAlign(const AlignOptions& o, Festival* festival) {
    auto bytes = readFile(o.recordingPath);
    if (!bytes) return bytes.error();
    auto audio = parseWav(*bytes, o.recordingPath);
    if (!audio) return audio.error();
    std::unique_ptr<Festival> own;
    auto chosen = Festival::givenOrStarted(festival, own, o.festival);
    if (!chosen) return chosen.error();
    auto aligned = alignTranscript(*audio, o.text, **chosen, o.aligner, o.recordingPath, o.textSource);
    if (!aligned) return aligned.error();
    return AlignedRecording{std::move(audio.value()), std::move(aligned.value())};
}

Result<AlignSummary> alignRecording(const AlignOptions& o, Festival* festival) {
    std::string why;
    if (!o.isValid(&why)) return makeError(why);
    const auto start = std::chrono::steady_clock::now();
    removeStaleTemporaries(o.textGridPath);
    auto done = readAndAlign(o, festival);
    if (!done) return done.error();
    AlignedSpeech& aligned = done->aligned;
    AlignSummary s;
    s.alignment = std::move(aligned.alignment);
    s.phoneConfidence = std::move(aligned.phoneConfidence);
    s.match = aligned.match;
    s.unsurePhones = aligned.unsurePhones;
    s.durationStretch = aligned.durationStretch;
    s.frequencyWarp = aligned.frequencyWarp;
    s.warnings = std::move(aligned.warnings);
    s.audioS = done->audio.durationS();
    if (auto st = writeFileAtomically(o.textGridPath, writeTextGrid(s.alignment, s.phoneConfidence)); !st)
        return st.error();
    s.written.push_back(o.textGridPath);
    s.wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return s;
}

// ---- Comparing boundaries ----

namespace {

// A phone as the comparison sees it: its name without stress, whether it is a vowel, and its span.
struct Spoken {
    std::string base;
    bool vowel = false;
    bool bilabial = false;
    double startS = 0, endS = 0;
    bool pauseAfter = false;
};

std::vector<Spoken> spokenPhones(const Alignment& a) {
    std::vector<Spoken> out;
    for (size_t k = 0; k < a.phones.size(); ++k) {
        const PhoneSegment& p = a.phones[k];
        if (p.phone == "#" || p.endS <= p.startS) {
            if (!out.empty()) out.back().pauseAfter = true;
            continue;
        }
        const PhoneInfo* info = findPhone(p.phone);
        std::string base = p.phone;
        if (!base.empty() && base.back() == '1') base.pop_back();
        // A geminate is one gesture, and synthesisers write it once or twice.
        if (!out.empty() && out.back().base == base && !out.back().pauseAfter &&
            std::abs(out.back().endS - p.startS) < 1e-6) {
            out.back().endS = p.endS;
            continue;
        }
        Spoken s;
        s.base = base;
        s.vowel = info && info->phoneClass == PhoneClass::Vowel;
        s.bilabial = info && info->lipPlace == LipPlace::Bilabial;
        s.startS = p.startS;
        s.endS = p.endS;
        out.push_back(s);
    }
    // A gap between segments is a pause too.
    for (size_t k = 0; k + 1 < out.size(); ++k)
        if (out[k + 1].startS > out[k].endS + 1e-6) out[k].pauseAfter = true;
    return out;
}

}  // namespace

BoundaryComparison compareBoundaries(const Alignment& reference, const Alignment& hypothesis) {
    const std::vector<Spoken> r = spokenPhones(reference), h = spokenPhones(hypothesis);
    BoundaryComparison c;
    c.referencePhones = int(r.size());
    // Edit distance: identical phones pair for free, two vowels for 0.5, anything else is a gap
    // on one side (cost 1 each).
    const size_t n = r.size(), m = h.size();
    std::vector<double> cost((n + 1) * (m + 1), 0.0);
    std::vector<uint8_t> move((n + 1) * (m + 1), 0);  // 0 pair, 1 skip reference, 2 skip hypothesis
    auto at = [&](size_t i, size_t j) { return i * (m + 1) + j; };
    for (size_t i = 1; i <= n; ++i) cost[at(i, 0)] = double(i), move[at(i, 0)] = 1;
    for (size_t j = 1; j <= m; ++j) cost[at(0, j)] = double(j), move[at(0, j)] = 2;
    auto pairCost = [&](size_t i, size_t j) {
        if (r[i].base == h[j].base) return 0.0;
        if (r[i].vowel && h[j].vowel) return 0.5;
        return 2.5;  // never better than skipping both
    };
    for (size_t i = 1; i <= n; ++i)
        for (size_t j = 1; j <= m; ++j) {
            double best = cost[at(i - 1, j - 1)] + pairCost(i - 1, j - 1);
            uint8_t mv = 0;
            if (cost[at(i - 1, j)] + 1 < best) best = cost[at(i - 1, j)] + 1, mv = 1;
            if (cost[at(i, j - 1)] + 1 < best) best = cost[at(i, j - 1)] + 1, mv = 2;
            cost[at(i, j)] = best;
            move[at(i, j)] = mv;
        }
    std::vector<std::pair<size_t, size_t>> pairs;
    for (size_t i = n, j = m; i > 0 || j > 0;) {
        const uint8_t mv = move[at(i, j)];
        if (i > 0 && j > 0 && mv == 0) {
            if (pairCost(i - 1, j - 1) < 1) pairs.push_back({i - 1, j - 1});
            --i, --j;
        } else if (i > 0 && (mv == 1 || j == 0)) {
            --i;
        } else {
            --j;
        }
    }
    std::reverse(pairs.begin(), pairs.end());
    c.matchedPhones = int(pairs.size());
    for (const auto& [i, j] : pairs) {
        c.errorsS.push_back(std::abs(r[i].startS - h[j].startS));
        if (r[i].pauseAfter && h[j].pauseAfter) c.errorsS.push_back(std::abs(r[i].endS - h[j].endS));
        if (r[i].bilabial && h[j].bilabial) {
            ++c.bilabials;
            const double middle = (h[j].startS + h[j].endS) / 2;
            c.bilabialsInside += middle >= r[i].startS && middle <= r[i].endS;
        }
    }
    return c;
}

// ---- labbra evaluate alignment ----

bool AlignmentEvaluationOptions::isValid(std::string* why) const {
    if (sentences < 1 || sentences > 200) return invalid(why, "sentences must be within 1-200");
    if (!(phoneJitter >= 0 && phoneJitter <= 0.6)) return invalid(why, "phoneJitter must be within 0-0.6");
    if (!(minRate >= 0.5 && minRate <= maxRate && maxRate <= 2))
        return invalid(why, "the rates must satisfy 0.5 <= minRate <= maxRate <= 2");
    if (!(pauseChance >= 0 && pauseChance <= 1)) return invalid(why, "pauseChance must be within 0-1");
    if (!(minPauseS > 0 && minPauseS <= maxPauseS && maxPauseS <= 3))
        return invalid(why, "the pauses must satisfy 0 < minPauseS <= maxPauseS <= 3 s");
    if (!(noiseSnrDb >= -10 && noiseSnrDb <= 60)) return invalid(why, "noiseSnrDb must be within -10-60 dB");
    if (!(reverbRt60S >= 0.05 && reverbRt60S <= 2)) return invalid(why, "reverbRt60S must be within 0.05-2 s");
    for (const std::string& c : conditions)
        if (c != "cross_speaker_clean" && c != "cross_speaker_noise" && c != "cross_speaker_reverb" &&
            c != "espeak_clean" && c != "corpus")
            return invalid(why, "unknown condition '" + c +
                                    "' (cross_speaker_clean, cross_speaker_noise, cross_speaker_reverb, espeak_clean, "
                                    "corpus)");
    if (std::count(conditions.begin(), conditions.end(), "corpus") && corpusDirectory.empty())
        return invalid(why, "the corpus condition needs --corpus DIR");
    return aligner.isValid(why);
}

namespace {

// Sentences for the test speakers: every Italian consonant and vowel, geminates, clusters,
// several lengths, declaratives and questions, commas where a reader pauses.
constexpr const char* kSentences[] = {
    "La pappa col pomodoro è pronta.",
    "Il gatto dorme sul divano della nonna.",
    "Domani mattina andiamo al mare con gli amici di Marco.",
    "Quanto costa questo libro di storia?",
    "Mio fratello lavora in una fabbrica vicino a Bologna.",
    "Gli gnocchi della zia sono buonissimi.",
    "Il treno per Firenze parte alle sette e mezza.",
    "Ho visto un bellissimo film ieri sera, ma era troppo lungo.",
    "La ragazza sceglie una camicia azzurra.",
    "Bevo un caffè al bar sotto casa ogni mattina.",
    "Le montagne sono coperte di neve bianca.",
    "Vorrei prenotare una camera doppia per tre notti.",
    "Il medico ha detto che devo riposare.",
    "Pietro fa sempre i compiti prima di cena.",
    "Abbiamo mangiato la pizza in piazza, vicino alla fontana.",
    "Chi ha lasciato la finestra aperta?",
    "Le foglie cadono dagli alberi in autunno.",
    "Il professore spiega la lezione con molta pazienza.",
    "Mamma compra il pane, il latte e le uova.",
    "Questa strada porta direttamente alla stazione.",
    "Il bambino gioca con la palla nel giardino.",
    "Luigi e Giovanna si sposano a giugno.",
    "Non trovo più le chiavi della macchina.",
    "Scusi, sa dov'è la farmacia più vicina?",
    "Il vento soffia forte sulla spiaggia deserta.",
    "Ogni sabato la famiglia va a trovare i nonni.",
    "Il cuoco prepara gli spaghetti con le vongole.",
    "Dopo la pioggia è uscito un arcobaleno.",
    "Sei mai stato a Venezia in primavera?",
    "Il giornale di oggi parla delle elezioni.",
    "Mi piace ascoltare la musica quando studio.",
    "La biblioteca chiude alle sei di sera.",
};
constexpr int kSentenceCount = int(sizeof kSentences / sizeof kSentences[0]);

Audio toAudio(const std::vector<float>& x, int rate) {
    Audio a;
    a.sampleRate = rate;
    a.samples.resize(x.size());
    // The level is brought under full scale as a whole (never clipped): reverberation adds energy.
    float peak = 1;
    for (float v : x) peak = std::max(peak, std::abs(v));
    const float scale = peak > 32000.0f ? 32000.0f / peak : 1.0f;
    for (size_t k = 0; k < x.size(); ++k) a.samples[k] = static_cast<int16_t>(std::lround(x[k] * scale));
    return a;
}

// White noise at an SNR measured against the speech (the samples louder than -40 dB of the peak
// RMS over 20 ms windows), so pauses do not lower the speech level the noise is set to.
Audio withNoise(const Audio& clean, double snrDb, Random& random) {
    std::vector<float> x(clean.samples.begin(), clean.samples.end());
    const size_t window = size_t(std::max(1, clean.sampleRate / 50));
    std::vector<double> energies;
    for (size_t k = 0; k + window <= x.size(); k += window) {
        double e = 0;
        for (size_t q = k; q < k + window; ++q) e += double(x[q]) * x[q];
        energies.push_back(e / double(window));
    }
    const double peak = energies.empty() ? 0.0 : *std::max_element(energies.begin(), energies.end());
    double speech = 0;
    int count = 0;
    for (double e : energies)
        if (e > peak * 1e-4) speech += e, ++count;
    const double speechPower = count > 0 ? speech / count : 0.0;
    const double sigma = std::sqrt(speechPower / std::pow(10.0, snrDb / 10.0));
    for (float& v : x) v += float(sigma * random.normal());
    return toAudio(x, clean.sampleRate);
}

// A room: the direct sound, then a diffuse tail of exponentially decaying noise (RT60) starting
// after 5 ms, at a direct-to-reverberant ratio of about 0 dB. Convolved directly (the impulse
// response is at most RT60 long).
Audio withReverb(const Audio& clean, double rt60S, Random& random) {
    const int rate = clean.sampleRate;
    const size_t length = size_t(rt60S * rate);
    std::vector<float> ir(length, 0.0f);
    ir[0] = 1.0f;
    const double decay = std::log(1000.0) / (rt60S * rate);  // -60 dB at RT60
    const size_t onset = size_t(0.005 * rate);
    double tailEnergy = 0;
    for (size_t k = onset; k < length; ++k) {
        ir[k] = float(random.normal() * std::exp(-decay * double(k - onset)));
        tailEnergy += double(ir[k]) * ir[k];
    }
    const float tailScale = float(1.0 / std::sqrt(std::max(tailEnergy, 1e-12)));
    for (size_t k = onset; k < length; ++k) ir[k] *= tailScale;
    const std::vector<float> x(clean.samples.begin(), clean.samples.end());
    std::vector<float> y(x.size() + length, 0.0f);
    std::vector<size_t> taps;
    for (size_t k = 0; k < length; ++k)
        if (ir[k] != 0) taps.push_back(k);
    for (size_t n = 0; n < x.size(); ++n) {
        if (x[n] == 0) continue;
        const float v = x[n];
        for (size_t k : taps) y[n + k] += v * ir[k];
    }
    return toAudio(y, rate);
}

// A speaker who is not Festival's: each phone's duration jittered, the rate changed, pauses at
// some word boundaries. The factors are drawn for as many phones and words as the text has.
Result<SpokenText> retimedSpeaker(Festival& festival, const std::string& text, const AlignmentEvaluationOptions& o,
                                  Random& random) {
    auto plain = festival.say(text, "sentence");
    if (!plain) return plain.error();
    Retiming t;
    t.durationStretch = 1.0 / random.uniform(o.minRate, o.maxRate);  // a rate of 1.25 speaks faster
    for (const PhoneSegment& p : plain->alignment.phones)
        if (p.phone != "#") t.phoneFactors.push_back(random.uniform(1 - o.phoneJitter, 1 + o.phoneJitter));
    for (size_t w = 0; w < plain->alignment.words.size(); ++w) {
        const bool last = w + 1 == plain->alignment.words.size();
        const bool pause = !last && random.uniform() < o.pauseChance;
        t.pauseAfterWordS.push_back(pause ? random.uniform(o.minPauseS, o.maxPauseS) : 0.0);
    }
    return festival.sayRetimed(text, t, "sentence");
}

// The recording's leading and trailing silence: what a microphone picks up before and after.
Audio padded(const Audio& a, double beforeS, double afterS) {
    Audio out;
    out.sampleRate = a.sampleRate;
    out.samples.assign(size_t(beforeS * a.sampleRate), 0);
    out.samples.insert(out.samples.end(), a.samples.begin(), a.samples.end());
    out.samples.insert(out.samples.end(), size_t(afterS * a.sampleRate), 0);
    return out;
}
Alignment shifted(const Alignment& a, double byS, double totalS) {
    Alignment out = a;
    for (PhoneSegment& p : out.phones) p.startS += byS, p.endS += byS;
    for (WordSegment& w : out.words) w.startS += byS, w.endS += byS;
    if (!out.phones.empty()) {
        if (out.phones.front().phone == "#")
            out.phones.front().startS = 0;
        else
            out.phones.insert(out.phones.begin(), {"#", 0.0, byS});
        if (out.phones.back().phone == "#")
            out.phones.back().endS = totalS;
        else
            out.phones.push_back({"#", out.phones.back().endS, totalS});
    }
    return out;
}

BoundaryErrors summarise(const std::vector<double>& errors, int bilabials, int inside) {
    BoundaryErrors b;
    b.boundaries = int(errors.size());
    b.bilabials = bilabials;
    b.bilabialInside = bilabials > 0 ? double(inside) / bilabials : 0.0;
    if (errors.empty()) return b;
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    auto quantile = [&](double q) {
        const double at = q * double(e.size() - 1);
        const size_t i = size_t(std::floor(at));
        const size_t j = std::min(i + 1, e.size() - 1);
        return e[i] + (at - double(i)) * (e[j] - e[i]);
    };
    b.medianMs = 1000 * quantile(0.5);
    b.p90Ms = 1000 * quantile(0.9);
    b.within40Ms = double(std::upper_bound(e.begin(), e.end(), 0.040) - e.begin()) / double(e.size());
    return b;
}

// One item to align: the recording, what is known of its phones, and its transcript.
struct TestItem {
    Audio recording;
    Alignment truth;
    std::string text;
    std::string alignerVoice;  // the Festival voice that aligns it (not the one that spoke it)
};

}  // namespace

std::string AlignmentEvaluationReport::briefReport() const {
    std::string out;
    char line[400];
    std::snprintf(line, sizeof line, "%-22s %5s %9s %9s %8s | %9s %9s %8s | %8s\n", "condition", "items", "median",
                  "p90", "<=40ms", "baseline", "p90", "<=40ms", "gain");
    out += line;
    for (const AlignmentConditionReport& c : conditions) {
        std::snprintf(line, sizeof line, "%-22s %5d %6.1f ms %6.1f ms %7.1f%% | %6.1f ms %6.1f ms %7.1f%% | %7.0f%%\n",
                      c.name.c_str(), c.items, c.aligner.medianMs, c.aligner.p90Ms, 100 * c.aligner.within40Ms,
                      c.baseline.medianMs, c.baseline.p90Ms, 100 * c.baseline.within40Ms, 100 * c.medianImprovement);
        out += line;
    }
    for (const std::string& w : warnings) out += "warning: " + w + "\n";
    return out;
}

std::string AlignmentEvaluationReport::json() const {
    nlohmann::ordered_json j;
    j["what"] = "boundary errors of labbra's aligner (Festival rendition + DTW) against known phone boundaries";
    j["speakers_are_synthetic"] = true;
    nlohmann::ordered_json conds = nlohmann::ordered_json::object();
    for (const AlignmentConditionReport& c : conditions) {
        nlohmann::ordered_json o;
        o["description"] = c.description;
        o["items"] = c.items;
        o["boundaries"] = c.aligner.boundaries;
        o["median_ms"] = c.aligner.medianMs;
        o["p90_ms"] = c.aligner.p90Ms;
        o["within_40ms"] = c.aligner.within40Ms;
        o["baseline_median_ms"] = c.baseline.medianMs;
        o["baseline_p90_ms"] = c.baseline.p90Ms;
        o["baseline_within_40ms"] = c.baseline.within40Ms;
        o["median_improvement"] = c.medianImprovement;
        o["rejected"] = c.rejected;
        o["wrong_transcripts"] = c.wrongTranscripts;
        o["wrong_transcripts_rejected"] = c.wrongTranscriptsRejected;
        o["wrong_transcripts_flagged"] = c.wrongTranscriptsFlagged;
        o["warned"] = c.warned;
        o["bilabials"] = c.aligner.bilabials;
        o["bilabial_closure_inside"] = c.aligner.bilabialInside;
        o["baseline_bilabial_closure_inside"] = c.baseline.bilabialInside;
        o["seconds_aligned"] = c.secondsAligned;
        o["wall_s"] = c.wallS;
        conds[c.name] = o;
    }
    j["conditions"] = conds;
    j["warnings"] = warnings;
    j["wall_s"] = wallS;
    return j.dump(2) + "\n";
}

namespace {

// The corpus: NAME.wav with NAME.TextGrid (its phones, and words), the text from NAME.txt or the
// words tier.
Result<std::vector<TestItem>> corpusItems(const std::string& directory, const std::string& voice,
                                          std::vector<std::string>& warnings) {
    std::error_code ec;
    if (!fs::is_directory(directory, ec)) return makeError(directory + ": not a directory");
    std::vector<fs::path> wavs;
    for (const auto& entry : fs::directory_iterator(directory, ec))
        if (entry.path().extension() == ".wav") wavs.push_back(entry.path());
    std::sort(wavs.begin(), wavs.end());
    std::vector<TestItem> items;
    for (const fs::path& wav : wavs) {
        fs::path grid = wav;
        grid.replace_extension(".TextGrid");
        if (!fs::exists(grid, ec)) {
            warnings.push_back(wav.string() + ": no " + grid.filename().string() + " beside it (skipped)");
            continue;
        }
        auto bytes = readFile(wav.string());
        if (!bytes) return bytes.error();
        auto audio = parseWav(*bytes, wav.string());
        if (!audio) return audio.error();
        auto gridText = readFile(grid.string());
        if (!gridText) return gridText.error();
        auto truth = parseAlignment(*gridText, grid.string(), AlignmentFormat::TextGrid);
        if (!truth) return truth.error();
        fs::path txt = wav;
        txt.replace_extension(".txt");
        std::string text;
        if (fs::exists(txt, ec)) {
            auto t = readFile(txt.string());
            if (!t) return t.error();
            text = *t;
        } else {
            for (const WordSegment& w : truth->words) text += (text.empty() ? "" : " ") + w.word;
        }
        if (text.find_first_not_of(" \t\r\n") == std::string::npos)
            return makeError(grid.string() + ": no words tier and no " + txt.filename().string() +
                             " (the aligner needs the text)");
        items.push_back({std::move(audio.value()), std::move(truth.value()), text, voice});
    }
    if (items.empty()) return makeError(directory + ": no NAME.wav + NAME.TextGrid pairs");
    return items;
}

}  // namespace

Result<AlignmentEvaluationReport> evaluateAlignment(const AlignmentEvaluationOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("evaluate alignment: " + why);
    if (!o.reportPath.empty()) removeStaleTemporaries(o.reportPath);
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::string> conditions = o.conditions;
    if (conditions.empty()) {
        conditions = {"cross_speaker_clean", "cross_speaker_noise", "cross_speaker_reverb", "espeak_clean"};
        if (!o.corpusDirectory.empty()) conditions.push_back("corpus");
    }
    FestivalOptions fo;
    fo.festivalPath = o.festivalPath;
    const std::vector<std::string> voices{"pc", "lp"};
    auto started = Festival::startVoices(voices, fo);
    if (!started) return started.error();
    std::map<std::string, std::unique_ptr<Festival>> festivals = std::move(started.value());
    const int sentences = std::min(o.sentences, kSentenceCount);
    AlignmentEvaluationReport report;

    // The cross-speaker recordings are made once; the conditions degrade copies of them.
    std::vector<TestItem> crossSpeaker;
    auto makeCrossSpeaker = [&]() -> Status {
        Random random{o.seed * 0x9E3779B97F4A7C15ull + 1};
        for (int s = 0; s < sentences; ++s) {
            // Even sentences are spoken by lp and aligned with pc, odd ones the other way round.
            const std::string speaker = s % 2 == 0 ? "lp" : "pc", aligner = s % 2 == 0 ? "pc" : "lp";
            auto spoken = retimedSpeaker(*festivals[speaker], kSentences[s], o, random);
            if (!spoken) return spoken.error();
            const double before = random.uniform(0.1, 0.8), after = random.uniform(0.1, 0.8);
            Audio recording = padded(spoken->audio, before, after);
            crossSpeaker.push_back(
                {recording, shifted(spoken->alignment, before, recording.durationS()), kSentences[s], aligner});
        }
        return {};
    };

    for (const std::string& condition : conditions) {
        const auto conditionStart = std::chrono::steady_clock::now();
        AlignmentConditionReport c;
        c.name = condition;
        std::vector<TestItem> items;
        // A seed of its own per condition, the same on every platform (no std::hash).
        uint64_t conditionSeed = 0;
        for (char ch : condition) conditionSeed = conditionSeed * 131 + uint8_t(ch);
        Random degrade{o.seed * 0xD1B54A32D192ED03ull + conditionSeed};
        if (condition.rfind("cross_speaker", 0) == 0) {
            if (crossSpeaker.empty())
                if (auto st = makeCrossSpeaker(); !st) return st.error();
            items = crossSpeaker;
            char d[300];
            std::snprintf(d, sizeof d,
                          "Festival lp aligned with pc's rendition and vice versa; each phone x[%.2f, %.2f], rate "
                          "%.2f-%.2fx, pauses at %.0f%% of word boundaries",
                          1 - o.phoneJitter, 1 + o.phoneJitter, o.minRate, o.maxRate, 100 * o.pauseChance);
            c.description = d;
            if (condition == "cross_speaker_noise") {
                for (TestItem& item : items) item.recording = withNoise(item.recording, o.noiseSnrDb, degrade);
                std::snprintf(d, sizeof d, ", white noise at %.0f dB SNR", o.noiseSnrDb);
                c.description += d;
            } else if (condition == "cross_speaker_reverb") {
                for (TestItem& item : items) item.recording = withReverb(item.recording, o.reverbRt60S, degrade);
                std::snprintf(d, sizeof d, ", a room of RT60 %.2f s", o.reverbRt60S);
                c.description += d;
            }
        } else if (condition == "espeak_clean") {
            auto espeak = Espeak::start();
            if (!espeak) return espeak.error();
            Random random{o.seed * 0x2545F4914F6CDD1Dull + 7};
            for (int s = 0; s < sentences; ++s) {
                auto spoken = (*espeak)->say(kSentences[s], "sentence");
                if (!spoken) return spoken.error();
                const double before = random.uniform(0.1, 0.8), after = random.uniform(0.1, 0.8);
                Audio recording = padded(spoken->audio, before, after);
                items.push_back({recording, shifted(spoken->alignment, before, recording.durationS()), kSentences[s],
                                 s % 2 == 0 ? "pc" : "lp"});
            }
            c.description =
                "espeak-ng's Italian voice (its own timing and timbre, 22.05 kHz), aligned with pc's and "
                "lp's renditions in turn";
        } else {
            auto corpus = corpusItems(o.corpusDirectory, "pc", report.warnings);
            if (!corpus) return corpus.error();
            items = std::move(corpus.value());
            c.description = "the recordings of " + o.corpusDirectory + " against their TextGrids, aligned with pc";
        }
        std::vector<double> errors, baselineErrors;
        int bilabials = 0, inside = 0, baseBilabials = 0, baseInside = 0;
        for (size_t k = 0; k < items.size(); ++k) {
            if (o.onProgress) o.onProgress(condition, int(k), int(items.size()));
            const TestItem& item = items[k];
            Festival& festival = *festivals[item.alignerVoice];
            const std::string name = condition + " item " + std::to_string(k + 1);
            auto aligned = alignTranscript(item.recording, item.text, festival, o.aligner, name);
            // The same recording with another item's transcript (when it is another): the aligner
            // should refuse it.
            const TestItem& other = items[(k + 1) % items.size()];
            if (other.text != item.text) {
                auto wrong = alignTranscript(item.recording, other.text, festival, o.aligner, name + " (wrong text)");
                ++c.wrongTranscripts;
                c.wrongTranscriptsRejected += !wrong;
                c.wrongTranscriptsFlagged += !wrong || !wrong->warnings.empty();
            }
            if (!aligned) {
                report.warnings.push_back(aligned.error().message);
                ++c.rejected;
                continue;
            }
            auto rendition = festival.say(item.text, name);
            if (!rendition) return rendition.error();  // it was said once already: Festival is gone
            const Alignment baseline = linearAlignment(item.recording, *rendition);
            const BoundaryComparison a = compareBoundaries(item.truth, aligned->alignment);
            const BoundaryComparison b = compareBoundaries(item.truth, baseline);
            errors.insert(errors.end(), a.errorsS.begin(), a.errorsS.end());
            baselineErrors.insert(baselineErrors.end(), b.errorsS.begin(), b.errorsS.end());
            bilabials += a.bilabials, inside += a.bilabialsInside;
            baseBilabials += b.bilabials, baseInside += b.bilabialsInside;
            c.secondsAligned += item.recording.durationS();
            c.warned += !aligned->warnings.empty();
            ++c.items;
        }
        c.aligner = summarise(errors, bilabials, inside);
        c.baseline = summarise(baselineErrors, baseBilabials, baseInside);
        c.medianImprovement = c.baseline.medianMs > 0 ? 1 - c.aligner.medianMs / c.baseline.medianMs : 0.0;
        c.wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - conditionStart).count();
        report.conditions.push_back(c);
    }
    report.wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!o.reportPath.empty())
        if (auto st = writeFileAtomically(o.reportPath, report.json()); !st) return st.error();
    return report;
}

}  // namespace labbra
