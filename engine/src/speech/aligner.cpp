// Forced alignment by dynamic time warping against Festival's rendition (aligner.h).
#include "labbra/speech/aligner.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numeric>

#include "speech/audio_features.h"
#include "util/options.h"
#include "util/random.h"

namespace labbra {

bool AlignerOptions::isValid(std::string* why) const {
    if (!(hopS >= 0.001 && hopS <= 0.02)) return invalid(why, "hopS must be within 0.001-0.02 s");
    if (!(windowS >= hopS && windowS <= 0.064)) return invalid(why, "windowS must be within hopS-0.064 s");
    if (!(coarseHopS >= 2 * hopS && coarseHopS <= 0.2)) return invalid(why, "coarseHopS must be within 2 hopS-0.2 s");
    if (!(refineRadiusS >= 2 * hopS && refineRadiusS <= 2.0))
        return invalid(why, "refineRadiusS must be within 2 hopS-2 s");
    if (!(bandFraction > 0.02 && bandFraction <= 1.0)) return invalid(why, "bandFraction must be within 0.02-1");
    if (!(minBandS >= 0.05 && minBandS <= maxBandS && maxBandS <= 600))
        return invalid(why, "minBandS and maxBandS must satisfy 0.05 <= minBandS <= maxBandS <= 600");
    if (maxDirectCells < 1000) return invalid(why, "maxDirectCells must be at least 1000");
    if (!(minPauseS >= 0 && minPauseS <= 2)) return invalid(why, "minPauseS must be within 0-2 s");
    if (!(unsureBelow >= 0 && unsureBelow <= 1)) return invalid(why, "unsureBelow must be within 0-1");
    if (!(unsureMinS >= 0 && unsureMinS <= 10)) return invalid(why, "unsureMinS must be within 0-10 s");
    if (!(minRateRatio >= 0.3 && minRateRatio < 1 && maxRateRatio > 1 && maxRateRatio <= 3))
        return invalid(why, "minRateRatio must be within 0.3-1 and maxRateRatio within 1-3");
    if (!(minMatch >= 0 && minMatch <= poorMatch && poorMatch <= 1))
        return invalid(why, "minMatch and poorMatch must satisfy 0 <= minMatch <= poorMatch <= 1");
    if (frequencyWarps.empty() || frequencyWarps.size() > 32)
        return invalid(why, "frequencyWarps needs 1-32 values (1.0 for none)");
    for (double w : frequencyWarps)
        if (!(w >= 0.6 && w <= 1.6)) return invalid(why, "frequencyWarps must be within 0.6-1.6");
    return true;
}

namespace {

using features::kDims;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kFeatureRate = 16000;

float frameDistance(const float* a, const float* b) {
    float sum = 0;
    for (int k = 0; k < kDims; ++k) {
        const float d = a[k] - b[k];
        sum += d * d;
    }
    return std::sqrt(sum);
}

// A sequence of feature frames for the warp: the frames themselves and, for the template, which
// of them may stretch over any number of recording frames or be skipped (pauses).
struct Sequence {
    std::vector<float> values;   // size() x kDims
    std::vector<uint8_t> pause;  // template only
    size_t size() const { return values.size() / kDims; }
    const float* frame(size_t k) const { return values.data() + k * kDims; }
};

// The rows of the warp that are searched: template frames lo[i]..hi[i] for recording frame i,
// both non-decreasing.
struct Band {
    std::vector<int> lo, hi;
};

// The moves into cell (i, j), stored one byte a cell. A value below kMaxSkip is the diagonal
// step from (i-1, j-1-value), the template frames in between being pauses that the recording
// leaves out.
constexpr uint8_t kMaxSkip = 250;
constexpr uint8_t kTemplateFast = 251;   // from (i-1, j-2): the recording twice as fast here
constexpr uint8_t kRecordingSlow = 252;  // from (i-2, j-1), (i-1, j) on the way: twice as slow
constexpr uint8_t kPauseHold = 253;      // from (i-1, j): a template pause stretched
constexpr uint8_t kStart = 254;          // the first recording frame
constexpr uint8_t kNone = 255;

// Dynamic time warping with the slope held within 1/2 and 2 except on pauses; the cost is the sum
// of the frame distances over the recording's frames, each counted once. Returns the template
// frame of every recording frame, empty when no path fits the band.
std::vector<int> warp(const Sequence& rec, const Sequence& tpl, const Band& band, double* meanCost) {
    const size_t n = rec.size(), m = tpl.size();
    std::vector<size_t> rowStart(n + 1, 0);
    for (size_t i = 0; i < n; ++i) rowStart[i + 1] = rowStart[i] + size_t(band.hi[i] - band.lo[i] + 1);
    std::vector<uint8_t> moves(rowStart[n], kNone);
    std::vector<double> rows[3];  // the rows i, i-1, i-2 (by i mod 3)
    std::vector<float> dist;      // d(i, j) of row i
    std::vector<float> prevDist;  // d(i-1, j)
    for (auto& r : rows) r.assign(size_t(m) + 1, kInf);
    // Whether template frames 0..j-1 are all pauses (the recording may start after them).
    std::vector<uint8_t> pausePrefix(m + 1, 1);
    for (size_t j = 0; j < m; ++j) pausePrefix[j + 1] = pausePrefix[j] && tpl.pause[j];
    auto rowAt = [&](long i) -> std::vector<double>& { return rows[size_t(i % 3)]; };
    auto at = [&](long i, long j) -> double {
        if (i < 0 || j < 0) return kInf;
        if (j < band.lo[size_t(i)] || j > band.hi[size_t(i)]) return kInf;
        return rowAt(i)[size_t(j)];
    };
    prevDist.assign(m, 0.0f);
    dist.assign(m, 0.0f);
    for (long i = 0; i < long(n); ++i) {
        const int lo = band.lo[size_t(i)], hi = band.hi[size_t(i)];
        std::vector<double>& row = rowAt(i);  // only [lo, hi] is read back, and all of it is written
        std::swap(dist, prevDist);
        for (int j = lo; j <= hi; ++j) dist[size_t(j)] = frameDistance(rec.frame(size_t(i)), tpl.frame(size_t(j)));
        uint8_t* mv = moves.data() + rowStart[size_t(i)];
        if (i == 0) {
            for (int j = lo; j <= hi; ++j) {
                row[size_t(j)] = pausePrefix[size_t(j)] ? double(dist[size_t(j)]) : kInf;
                if (pausePrefix[size_t(j)]) mv[j - lo] = kStart;
            }
            continue;
        }
        // The best diagonal predecessor, skipping pauses: (i-1, j-1-k) with frames j-k..j-1 pauses.
        double runBest = kInf;
        int runSkip = 0;
        for (int j = lo; j <= hi; ++j) {
            // Extend the run of skippable frames by frame j-1, or restart it.
            if (j >= 1) {
                if (runBest < kInf && tpl.pause[size_t(j - 1)] && runSkip + 1 < kMaxSkip) {
                    ++runSkip;
                } else {
                    runBest = kInf;
                }
                const double diagonal = at(i - 1, j - 1);
                if (diagonal <= runBest) {
                    runBest = diagonal;
                    runSkip = 0;
                }
            }
            double best = runBest;
            uint8_t move = best < kInf ? uint8_t(runSkip) : kNone;
            if (const double fast = at(i - 1, j - 2); fast < best) {
                best = fast;
                move = kTemplateFast;
            }
            if (i >= 2 && j >= 1 && j >= band.lo[size_t(i - 1)] && j <= band.hi[size_t(i - 1)]) {
                if (const double slow = at(i - 2, j - 1) + prevDist[size_t(j)]; slow < best) {
                    best = slow;
                    move = kRecordingSlow;
                }
            }
            if (tpl.pause[size_t(j)]) {
                if (const double hold = at(i - 1, j); hold < best) {
                    best = hold;
                    move = kPauseHold;
                }
            }
            row[size_t(j)] = best < kInf ? best + dist[size_t(j)] : kInf;
            mv[j - lo] = best < kInf ? move : kNone;
        }
    }
    // The end: the last recording frame on the last template frame, or on any frame followed
    // only by pauses.
    const long last = long(n) - 1;
    long endJ = -1;
    double endCost = kInf;
    for (int j = band.hi[size_t(last)]; j >= band.lo[size_t(last)]; --j) {
        if (j < long(m) - 1 && !tpl.pause[size_t(j + 1)]) break;
        if (const double c = at(last, j); c < endCost) {
            endCost = c;
            endJ = j;
        }
    }
    if (endJ < 0) return {};
    std::vector<int> templateOf(n, 0);
    long i = last, j = endJ;
    while (i >= 0) {
        templateOf[size_t(i)] = int(j);
        const uint8_t mv = moves[rowStart[size_t(i)] + size_t(j - band.lo[size_t(i)])];
        if (mv == kStart) break;
        if (mv < kMaxSkip) {
            j -= 1 + mv;
            i -= 1;
        } else if (mv == kTemplateFast) {
            j -= 2;
            i -= 1;
        } else if (mv == kRecordingSlow) {
            templateOf[size_t(i - 1)] = int(j);
            j -= 1;
            i -= 2;
        } else if (mv == kPauseHold) {
            i -= 1;
        } else {
            return {};  // cannot happen: every stored cell has a predecessor
        }
    }
    if (meanCost) *meanCost = endCost / double(n);
    return templateOf;
}

// Makes a band one the warp can walk: it holds the first and the last cell, and both of its
// edges only move forwards.
void closeBand(Band& b, size_t m) {
    const size_t n = b.lo.size();
    b.lo[0] = 0;
    b.hi[n - 1] = int(m) - 1;
    for (size_t i = 1; i < n; ++i) b.lo[i] = std::max(b.lo[i], b.lo[i - 1]);
    for (size_t i = n - 1; i-- > 0;) b.hi[i] = std::min(b.hi[i], b.hi[i + 1]);
    for (size_t i = 0; i < n; ++i) b.hi[i] = std::max(b.hi[i], b.lo[i]);
}

// A band of half-width `half` around the line that pairs the recording's and the template's
// speech in proportion: row i is centred on the template frame that has as large a share of
// the template's speech before it as row i has of the recording's. Pauses on either side then
// move the centre the way they move the path, so a long recording needs no wide band.
Band speechBand(const std::vector<uint8_t>& recSpeech, const std::vector<uint8_t>& tplSpeech, double half) {
    const size_t n = recSpeech.size(), m = tplSpeech.size();
    std::vector<double> tplCount(m + 1, 0.0);
    for (size_t j = 0; j < m; ++j) tplCount[j + 1] = tplCount[j] + tplSpeech[j];
    double recTotal = 0;
    for (uint8_t v : recSpeech) recTotal += v;
    const double scale = recTotal > 0 ? tplCount[m] / recTotal : 0.0;
    Band b;
    b.lo.resize(n);
    b.hi.resize(n);
    double recCount = 0;
    for (size_t i = 0; i < n; ++i) {
        recCount += recSpeech[i];
        const double target = recCount * scale;
        const long centre =
            long(std::lower_bound(tplCount.begin() + 1, tplCount.end(), target - 1e-9) - tplCount.begin()) - 1;
        b.lo[i] = std::clamp(int(std::floor(double(centre) - half)), 0, int(m) - 1);
        b.hi[i] = std::clamp(int(std::ceil(double(centre) + half)), 0, int(m) - 1);
    }
    closeBand(b, m);
    return b;
}

// Per group, whether any of its fine frames is speech.
std::vector<uint8_t> groupedSpeech(const std::vector<uint8_t>& fine, const std::vector<int>& first) {
    std::vector<uint8_t> out(first.size() - 1, 0);
    for (size_t g = 0; g + 1 < first.size(); ++g)
        for (int k = first[g]; k < first[g + 1]; ++k) out[g] = out[g] || fine[size_t(k)];
    return out;
}

// Groups of consecutive frames averaged into one (the coarse pass). A template frame that may
// be a pause inserted at a word boundary stays a group of its own, so the coarse pass sees it.
struct Grouping {
    Sequence coarse;
    std::vector<int> first;  // the first fine frame of each group; first.back() = fine count
};
Grouping group(const Sequence& fine, size_t factor, const std::vector<uint8_t>& alone) {
    Grouping g;
    const size_t n = fine.size();
    size_t k = 0;
    while (k < n) {
        size_t end = k + 1;
        if (alone.empty() || !alone[k])
            while (end < n && end - k < factor && (alone.empty() || !alone[end])) ++end;
        g.first.push_back(int(k));
        std::vector<float> mean(kDims, 0.0f);
        bool allPause = true;
        for (size_t f = k; f < end; ++f) {
            for (int d = 0; d < kDims; ++d) mean[size_t(d)] += fine.frame(f)[d] / float(end - k);
            allPause = allPause && !fine.pause.empty() && fine.pause[f];
        }
        g.coarse.values.insert(g.coarse.values.end(), mean.begin(), mean.end());
        if (!fine.pause.empty()) g.coarse.pause.push_back(allPause);
        k = end;
    }
    g.first.push_back(int(n));
    return g;
}

// The fine band around a coarse path: every fine cell of the coarse cells the path took, widened
// by `radius` fine frames both ways.
Band refinedBand(const std::vector<int>& coarsePath, const Grouping& rec, const Grouping& tpl, int radius) {
    const size_t n = size_t(rec.first.back()), m = size_t(tpl.first.back());
    std::vector<int> minJ(n, int(m) - 1), maxJ(n, 0);
    for (size_t ci = 0; ci < coarsePath.size(); ++ci) {
        const int cj = coarsePath[ci];
        for (int i = rec.first[ci]; i < rec.first[ci + 1]; ++i) {
            minJ[size_t(i)] = std::min(minJ[size_t(i)], tpl.first[size_t(cj)]);
            maxJ[size_t(i)] = std::max(maxJ[size_t(i)], tpl.first[size_t(cj) + 1] - 1);
        }
    }
    Band b;
    b.lo.assign(n, 0);
    b.hi.assign(n, int(m) - 1);
    for (size_t i = 0; i < n; ++i) {
        int lo = int(m) - 1, hi = 0;
        const size_t from = size_t(std::max<long>(0, long(i) - radius)), to = std::min(n - 1, i + size_t(radius));
        // minJ and maxJ are non-decreasing, so the window's extremes are at its ends.
        lo = std::min(lo, minJ[from]);
        hi = std::max(hi, maxJ[to]);
        b.lo[i] = std::max(0, lo - radius);
        b.hi[i] = std::min(int(m) - 1, hi + radius);
    }
    closeBand(b, m);
    return b;
}

Sequence sequenceOf(const features::Features& f) {
    Sequence s;
    s.values = f.values;
    return s;
}

std::vector<float> at16k(const Audio& audio) {
    return features::resample(audio.samples, audio.sampleRate, kFeatureRate);
}

std::string timeText(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2f s", s);
    return b;
}

}  // namespace

Alignment linearAlignment(const Audio& recording, const SpokenText& synthetic) {
    Alignment out;
    features::FeatureOptions fo;
    const features::Features f = features::computeFeatures(at16k(recording), fo);
    const std::vector<uint8_t> speech = features::speechFrames(f);
    const auto firstSpeech = std::find(speech.begin(), speech.end(), 1);
    const auto lastSpeech = std::find(speech.rbegin(), speech.rend(), 1);
    const double duration = recording.durationS();
    double recStart = 0, recEnd = duration;
    if (firstSpeech != speech.end()) {
        recStart = f.frameTimeS(double(firstSpeech - speech.begin()) - 0.5);
        recEnd = f.frameTimeS(double(speech.rend() - lastSpeech - 1) + 0.5);
    }
    const std::vector<PhoneSegment>& phones = synthetic.alignment.phones;
    double tplStart = 0, tplEnd = synthetic.alignment.durationS();
    for (const PhoneSegment& p : phones)
        if (p.phone != "#") {
            tplStart = p.startS;
            break;
        }
    for (auto p = phones.rbegin(); p != phones.rend(); ++p)
        if (p->phone != "#") {
            tplEnd = p->endS;
            break;
        }
    const double scale = tplEnd > tplStart ? (recEnd - recStart) / (tplEnd - tplStart) : 1.0;
    auto map = [&](double t) { return std::clamp(recStart + (t - tplStart) * scale, 0.0, duration); };
    for (const PhoneSegment& p : phones) out.phones.push_back({p.phone, map(p.startS), map(p.endS)});
    if (!out.phones.empty()) {
        out.phones.front().startS = 0;
        out.phones.back().endS = duration;
    }
    for (const WordSegment& w : synthetic.alignment.words) out.words.push_back({w.word, map(w.startS), map(w.endS)});
    return out;
}

namespace {

features::FeatureOptions featureOptions(const AlignerOptions& options, int recordingRate, int syntheticRate) {
    features::FeatureOptions fo;
    fo.hopS = options.hopS;
    fo.windowS = options.windowS;
    // Both sides see the band the narrower of the two carries.
    fo.highHz = std::min({fo.highHz, 0.46 * recordingRate, 0.46 * syntheticRate});
    return fo;
}

// alignSynthetic with the recording's features already computed (alignTranscript needs them
// first, for the speaking rate).
Result<AlignedSpeech> alignWithFeatures(const Audio& recording, const features::Features& recF,
                                        const SpokenText& synthetic, const AlignerOptions& options,
                                        std::string_view sourceName) {
    const std::string src(sourceName);
    if (synthetic.audio.samples.empty() || synthetic.alignment.phones.empty())
        return makeError("aligner: the synthetic rendition has no audio or no phones");
    const features::FeatureOptions fo = featureOptions(options, recording.sampleRate, synthetic.audio.sampleRate);
    const std::vector<float> tplSamples = at16k(synthetic.audio);
    const features::Features tplF = features::computeFeatures(tplSamples, fo);
    if (recF.frames() < 4)
        return makeError(src + ": the recording is too short to align (" + timeText(recording.durationS()) + ")");
    if (tplF.frames() < 4) return makeError("aligner: the synthetic rendition is too short");
    const std::vector<uint8_t> recSpeech = features::speechFrames(recF);
    const size_t speechCount = size_t(std::count(recSpeech.begin(), recSpeech.end(), 1));
    if (speechCount * options.hopS < 0.05) return makeError(src + ": the recording is silent (no speech found)");

    // ---- The template: Festival's frames, its pauses, and an optional pause at each word boundary.
    const std::vector<PhoneSegment>& phones = synthetic.alignment.phones;
    const double hop = options.hopS, half = options.windowS / 2;
    auto framePosition = [&](double t) { return (t - half) / hop; };  // fractional frame index
    const size_t tplFrames = tplF.frames();
    std::vector<uint8_t> framePause(tplFrames, 0);
    for (const PhoneSegment& p : phones) {
        if (p.phone != "#") continue;
        const long a = std::max<long>(0, long(std::ceil(framePosition(p.startS)))),
                   b = std::min<long>(long(tplFrames) - 1, long(std::floor(framePosition(p.endS))));
        for (long k = a; k <= b; ++k) framePause[size_t(k)] = 1;
    }
    // Word boundaries with no pause between the words: where a speaker may pause.
    std::vector<double> optionalPauseAt;  // template seconds
    for (size_t k = 1; k < phones.size(); ++k) {
        if (phones[k].phone == "#" || phones[k - 1].phone == "#") continue;
        for (const WordSegment& w : synthetic.alignment.words)
            if (std::abs(w.startS - phones[k].startS) < 1e-4) {
                optionalPauseAt.push_back(phones[k].startS);
                break;
            }
    }
    std::vector<uint8_t> inserted;   // 1 for an optional pause frame
    std::vector<int> insertedIndex;  // the extended index of each optional pause
    {
        size_t next = 0;
        for (size_t k = 0; k < tplFrames; ++k) {
            // An optional pause goes before the first frame centred after the boundary.
            while (next < optionalPauseAt.size() && framePosition(optionalPauseAt[next]) <= double(k)) {
                insertedIndex.push_back(int(inserted.size()));
                inserted.push_back(1);
                ++next;
            }
            inserted.push_back(0);
        }
    }
    // Silence is one frame: the mean of Festival's quiet pause frames stands for all of them and
    // for every optional pause, so the warp gains nothing by holding one pause rather than
    // another (with several slightly different silences, a speaker's long silence goes to the
    // one that resembles it most, dragging the phones around it along).
    const std::vector<uint8_t> festivalSpeech = features::speechFrames(tplF);
    auto templateFrames = [&](const features::Features& f) {
        std::vector<float> silence(kDims, 0.0f);
        size_t count = 0;
        for (size_t k = 0; k < tplFrames; ++k)
            if (framePause[k] && !festivalSpeech[k]) {
                for (int d = 0; d < kDims; ++d) silence[size_t(d)] += f.frame(k)[d];
                ++count;
            }
        if (count == 0) {
            const size_t quietest =
                size_t(std::min_element(f.logEnergy.begin(), f.logEnergy.end()) - f.logEnergy.begin());
            std::copy_n(f.frame(quietest), kDims, silence.begin());
        } else {
            for (float& v : silence) v /= float(count);
        }
        Sequence t;
        size_t k = 0;
        for (uint8_t isInserted : inserted) {
            if (isInserted || (framePause[k] && !festivalSpeech[k])) {
                t.values.insert(t.values.end(), silence.begin(), silence.end());
                t.pause.push_back(1);
            } else {
                t.values.insert(t.values.end(), f.frame(k), f.frame(k) + kDims);
                t.pause.push_back(framePause[k]);
            }
            k += !isInserted;
        }
        return t;
    };
    // Original fractional frame position -> extended position (inserted frames counted in).
    std::vector<int> originalIndex;  // extended index of each original frame
    for (size_t e = 0; e < inserted.size(); ++e)
        if (!inserted[e]) originalIndex.push_back(int(e));
    auto extended = [&](double position) {
        const double clamped = std::clamp(position, 0.0, double(tplFrames) - 1);
        const size_t k = size_t(std::floor(clamped));
        const size_t k1 = std::min(k + 1, tplFrames - 1);
        const double frac = clamped - double(k);
        // Between two original frames with an inserted frame between them, the boundary sits
        // in the inserted frame's place.
        return originalIndex[k] + frac * double(originalIndex[k1] - originalIndex[k]);
    };

    Sequence rec = sequenceOf(recF);
    const size_t n = rec.size();

    // ---- The band: the recording's speech paired with the template's in proportion.
    std::vector<uint8_t> tplSpeech;  // extended frames; an optional pause is not speech
    {
        size_t k = 0;
        for (uint8_t isInserted : inserted) tplSpeech.push_back(isInserted ? 0 : festivalSpeech[k++]);
    }
    const double speechLength =
        double(std::max<size_t>(speechCount, size_t(std::count(tplSpeech.begin(), tplSpeech.end(), 1))));
    const double bandHalf =
        std::clamp(options.bandFraction * speechLength, options.minBandS / hop, options.maxBandS / hop);

    // ---- The warp: a coarse pass, then the fine pass in a band around it (or, when that is
    // small enough, directly in the speech band).
    const size_t factor = size_t(std::max(2.0, std::round(options.coarseHopS / hop)));
    const Grouping recG = group(rec, factor, {});
    const std::vector<uint8_t> recCoarseSpeech = groupedSpeech(recSpeech, recG.first);
    auto coarseWarp = [&](const Grouping& g, const std::vector<uint8_t>& speech, double* cost) {
        return warp(recG.coarse, g.coarse,
                    speechBand(recCoarseSpeech, groupedSpeech(speech, g.first), bandHalf / double(factor)), cost);
    };
    // Vocal-tract length normalisation: Festival's voice is read through the filter-bank warp
    // whose frames lie closest to the recording's along the unwarped voice's coarse path (a man's
    // voice against a woman's, or the reverse); the coarse pass is then run again with it.
    Sequence tpl = templateFrames(tplF);
    Grouping tplG = group(tpl, factor, inserted);
    double chosenWarp = 1, coarseCost = 0;
    std::vector<int> coarsePath = coarseWarp(tplG, tplSpeech, &coarseCost);
    if (coarsePath.empty())
        return makeError(src + ": the recording could not be aligned with the text (no warp fits: is it the same " +
                         "text, spoken at most twice as fast or slow as Festival?)");
    {
        auto pathCost = [&](const Grouping& g) {
            double sum = 0;
            for (size_t ci = 0; ci < coarsePath.size(); ++ci)
                sum += frameDistance(recG.coarse.frame(ci), g.coarse.frame(size_t(coarsePath[ci])));
            return sum;
        };
        double best = pathCost(tplG);
        Sequence bestTpl;
        Grouping bestG;
        for (const double frequencyWarp : options.frequencyWarps) {
            if (frequencyWarp == 1.0) continue;
            features::FeatureOptions wo = fo;
            wo.frequencyWarp = frequencyWarp;
            Sequence candidate = templateFrames(features::computeFeatures(tplSamples, wo));
            Grouping g = group(candidate, factor, inserted);
            if (const double c = pathCost(g); c < best) {
                best = c;
                chosenWarp = frequencyWarp;
                bestTpl = std::move(candidate);
                bestG = std::move(g);
            }
        }
        if (chosenWarp != 1.0) {
            std::vector<int> path = coarseWarp(bestG, tplSpeech, &coarseCost);
            if (path.empty())
                return makeError(src + ": the recording could not be aligned with the text (no warp fits)");
            tpl = std::move(bestTpl);
            tplG = std::move(bestG);
            coarsePath = std::move(path);
        }
    }
    const size_t m = tpl.size();
    double meanCost = 0;
    std::vector<int> templateOf;
    const Band direct = speechBand(recSpeech, tplSpeech, bandHalf);
    long directCells = 0;
    for (size_t i = 0; i < n; ++i) directCells += direct.hi[i] - direct.lo[i] + 1;
    const bool usedDirect = directCells <= options.maxDirectCells;
    if (usedDirect)
        templateOf = warp(rec, tpl, direct, &meanCost);
    else
        templateOf = warp(rec, tpl, refinedBand(coarsePath, recG, tplG, int(std::lround(options.refineRadiusS / hop))),
                          &meanCost);
    if (templateOf.empty())
        return makeError(src + ": the recording could not be aligned with the text (no warp fits: is it the same " +
                         "text, spoken at most twice as fast or slow as Festival?)");

    // ---- How well the recording matches the text. A decoy template holds Festival's phones in a
    // shuffled order (its pauses where they were): the same voice and the same sounds, in an
    // order the recording does not have. Speaker, channel, noise and room raise the template's
    // and the decoy's costs alike; only the right words make the template clearly cheaper. The
    // decoy is warped like the template: in the fine band when the recording is short enough,
    // else coarsely (per recording frame, the coarse frame's distances stand for it).
    std::vector<float> pathDistance(n), decoyDistance(n);
    for (size_t i = 0; i < n; ++i) pathDistance[i] = frameDistance(rec.frame(i), tpl.frame(size_t(templateOf[i])));
    {
        Sequence decoy;
        std::vector<uint8_t> decoySpeech, decoyInserted;
        {
            std::vector<std::pair<int, int>> spans;  // the extended frames of each phone
            std::vector<size_t> speechPhones;
            for (const PhoneSegment& p : phones) {
                const int from = std::clamp(int(std::lround(extended(framePosition(p.startS)))), 0, int(m));
                const int to = std::clamp(int(std::lround(extended(framePosition(p.endS)))), 0, int(m));
                if (p.phone != "#") speechPhones.push_back(spans.size());
                spans.push_back({from, std::max(from, to)});
            }
            std::vector<size_t> order = speechPhones;
            // A fixed shuffle: the score is deterministic. (A text of under four phones is not
            // checked against its decoy at all: below.)
            Random shuffle{0x5DEECE66Dull};
            for (size_t k = order.size(); k > 1; --k)
                std::swap(order[k - 1], order[std::min(k - 1, size_t(shuffle.uniform() * double(k)))]);
            auto copy = [&](int from, int to) {
                for (int j = from; j < to; ++j) {
                    decoy.values.insert(decoy.values.end(), tpl.frame(size_t(j)), tpl.frame(size_t(j)) + kDims);
                    decoy.pause.push_back(tpl.pause[size_t(j)]);
                    decoySpeech.push_back(tplSpeech[size_t(j)]);
                    decoyInserted.push_back(inserted[size_t(j)]);
                }
            };
            int covered = 0;
            size_t next = 0;
            for (size_t k = 0; k < spans.size(); ++k) {
                if (spans[k].first > covered) copy(covered, spans[k].first);
                const bool speech = phones[k].phone != "#";
                const auto [from, to] = speech ? spans[order[next++]] : spans[k];
                copy(from, to);
                covered = std::max(covered, spans[k].second);
            }
            if (covered < int(m)) copy(covered, int(m));
        }
        if (usedDirect) {
            const std::vector<int> decoyPath = warp(rec, decoy, speechBand(recSpeech, decoySpeech, bandHalf), nullptr);
            for (size_t i = 0; i < n; ++i)
                decoyDistance[i] = decoyPath.empty() ? pathDistance[i]
                                                     : frameDistance(rec.frame(i), decoy.frame(size_t(decoyPath[i])));
        } else {
            const Grouping decoyG = group(decoy, factor, decoyInserted);
            const std::vector<int> decoyPath =
                warp(recG.coarse, decoyG.coarse,
                     speechBand(recCoarseSpeech, groupedSpeech(decoySpeech, decoyG.first), bandHalf / double(factor)),
                     nullptr);
            for (size_t ci = 0; ci < coarsePath.size(); ++ci) {
                const float* r = recG.coarse.frame(ci);
                const float onPath = frameDistance(r, tplG.coarse.frame(size_t(coarsePath[ci])));
                const float onDecoy =
                    decoyPath.empty() ? onPath : frameDistance(r, decoyG.coarse.frame(size_t(decoyPath[ci])));
                for (int i = recG.first[ci]; i < recG.first[ci + 1]; ++i) {
                    pathDistance[size_t(i)] = onPath;
                    decoyDistance[size_t(i)] = onDecoy;
                }
            }
        }
    }
    // The margin of a stretch of the recording: how much cheaper the template is than the decoy
    // (0 or less: no cheaper at all).
    auto marginOver = [&](long from, long to) {
        double onPath = 0, onDecoy = 0;
        for (long i = std::max(0L, from); i <= std::min(long(n) - 1, to); ++i)
            if (recSpeech[size_t(i)]) onPath += pathDistance[size_t(i)], onDecoy += decoyDistance[size_t(i)];
        return onDecoy > 0 ? 1 - onPath / onDecoy : 0.1;
    };
    // A margin of 10 % is a clear match (measured: recordings of the text 4-13 %, of other
    // sentences -3-5 %; docs/speech.md).
    constexpr double kClearMargin = 0.1;
    const double margin = marginOver(0, long(n) - 1);
    AlignedSpeech out;
    out.frequencyWarp = chosenWarp;
    out.match = std::clamp(margin / kClearMargin, 0.0, 1.0);
    // A word of one to three phones has too few to shuffle into a decoy that tells: its match is
    // reported, not held against it.
    size_t speechPhones = 0;
    for (const PhoneSegment& p : phones) speechPhones += p.phone != "#";
    const bool checkable = speechPhones >= 4;
    if (!checkable)
        out.warnings.push_back(src + ": the text is too short (" + std::to_string(speechPhones) +
                               (speechPhones == 1 ? " phone" : " phones") +
                               ") to check that it is what the recording says");
    if (checkable && out.match < options.minMatch) {
        char b[160];
        std::snprintf(b, sizeof b, "%.2f, below %.2f", out.match, options.minMatch);
        return makeError(src + ": the recording does not match the text (match " + b +
                         "): is the transcript what was said?");
    }

    // ---- Template positions -> recording times.
    // The recording position of a template boundary: after the last recording frame mapped before it.
    auto recordingTime = [&](double tplPosition) {
        const auto it = std::lower_bound(templateOf.begin(), templateOf.end(), tplPosition,
                                         [](int j, double p) { return double(j) < p; });
        const double i = double(it - templateOf.begin());  // the first frame at or after the boundary
        // Rounded to the microsecond: frame times are multiples of the hop, not their float sums.
        return std::clamp(std::round(recF.frameTimeS(i - 0.5) * 1e6) / 1e6, 0.0, recording.durationS());
    };
    const double duration = recording.durationS();
    auto tplTime = [&](double t) { return recordingTime(extended(framePosition(t))); };
    Alignment& a = out.alignment;
    size_t nextOptional = 0;
    for (size_t k = 0; k < phones.size(); ++k) {
        const PhoneSegment& p = phones[k];
        double start = k == 0 ? 0.0 : tplTime(p.startS);
        // A pause the speaker made at this word boundary (frames held on the inserted pause frame).
        if (nextOptional < insertedIndex.size() && std::abs(optionalPauseAt[nextOptional] - p.startS) < 1e-9) {
            const long e = insertedIndex[nextOptional++];
            {
                const double from = recordingTime(double(e)), to = recordingTime(double(e) + 1);
                if (to - from >= options.minPauseS) {
                    if (!a.phones.empty()) a.phones.back().endS = from;
                    a.phones.push_back({"#", from, to});
                    start = to;
                } else {
                    start = std::round((from + to) / 2 * 1e6) / 1e6;
                    if (!a.phones.empty()) a.phones.back().endS = start;
                }
            }
        }
        if (!a.phones.empty()) a.phones.back().endS = start;
        a.phones.push_back({p.phone, start, duration});
    }
    // Every phone at least one frame long, in order (a warp may squeeze a short phone to nothing).
    for (size_t k = 1; k < a.phones.size(); ++k) {
        a.phones[k].startS =
            std::max(a.phones[k].startS, a.phones[k - 1].startS + (a.phones[k - 1].phone == "#" ? 0.0 : hop));
        a.phones[k - 1].endS = a.phones[k].startS;
    }
    for (size_t k = a.phones.size(); k-- > 1;)
        if (a.phones[k].startS > duration - hop * double(a.phones.size() - k)) {
            a.phones[k].startS = std::max(0.0, duration - hop * double(a.phones.size() - k));
            a.phones[k - 1].endS = a.phones[k].startS;
        }
    a.phones.back().endS = duration;
    // Merge pauses that ended up next to each other.
    std::vector<PhoneSegment> merged;
    for (const PhoneSegment& p : a.phones) {
        if (p.endS <= p.startS && p.phone == "#") continue;
        if (!merged.empty() && merged.back().phone == "#" && p.phone == "#")
            merged.back().endS = p.endS;
        else
            merged.push_back(p);
    }
    a.phones = std::move(merged);
    // Words: their first and last phones' times. Festival's words are in its phones' order.
    {
        size_t k = 0;
        std::vector<size_t> speechPhone;  // index in a.phones of each non-pause template phone
        for (size_t q = 0; q < a.phones.size(); ++q)
            if (a.phones[q].phone != "#") speechPhone.push_back(q);
        std::vector<double> tplSpeechStart;
        for (const PhoneSegment& p : phones)
            if (p.phone != "#") tplSpeechStart.push_back(p.startS);
        for (const WordSegment& w : synthetic.alignment.words) {
            while (k < tplSpeechStart.size() && tplSpeechStart[k] < w.startS - 1e-4) ++k;
            size_t last = k;
            while (last + 1 < tplSpeechStart.size() && tplSpeechStart[last + 1] < w.endS - 1e-4) ++last;
            if (k >= speechPhone.size()) break;
            a.words.push_back({w.word, a.phones[speechPhone[k]].startS,
                               a.phones[speechPhone[std::min(last, speechPhone.size() - 1)]].endS});
        }
    }

    // ---- Confidence per phone: the match over its word or the 0.6 s around it, whichever is
    // longer (a short word alone is too short to tell), and 1 for a pause.
    auto frameOf = [&](double t) { return long(std::lround(framePosition(t))); };
    for (const PhoneSegment& p : a.phones) {
        double from = p.startS, to = p.endS;
        for (const WordSegment& w : a.words)
            if (p.phone != "#" && w.startS <= p.startS + 1e-9 && w.endS >= p.endS - 1e-9) from = w.startS, to = w.endS;
        const double middle = (p.startS + p.endS) / 2;
        from = std::min(from, middle - 0.3);
        to = std::max(to, middle + 0.3);
        // Against the recording's own margin when that is low (a reverberant room, noise): the
        // stretches that match worse than the rest are the unsure ones.
        out.phoneConfidence.push_back(p.phone == "#" ? 1.0
                                                     : std::clamp(marginOver(frameOf(from), frameOf(to) - 1) /
                                                                      std::clamp(margin, 0.02, kClearMargin),
                                                                  0.0, 1.0));
    }
    if (checkable && out.match < options.poorMatch) {
        char b[160];
        std::snprintf(b, sizeof b, "%.2f", out.match);
        out.warnings.push_back(src + ": the recording matches the text poorly (match " + b +
                               "): check that the transcript is what was said");
    }
    for (size_t k = 0; k < a.phones.size(); ++k)
        out.unsurePhones += a.phones[k].phone != "#" && out.phoneConfidence[k] < options.unsureBelow;
    // ---- Unsure stretches: runs of speech phones under the threshold, named by their words.
    for (size_t k = 0; k < a.phones.size();) {
        if (a.phones[k].phone == "#" || out.phoneConfidence[k] >= options.unsureBelow) {
            ++k;
            continue;
        }
        size_t end = k;
        while (end + 1 < a.phones.size() &&
               (a.phones[end + 1].phone == "#" || out.phoneConfidence[end + 1] < options.unsureBelow))
            ++end;
        while (end > k && a.phones[end].phone == "#") --end;
        if (a.phones[end].endS - a.phones[k].startS < options.unsureMinS) {
            k = end + 1;
            continue;
        }
        std::string words;
        for (const WordSegment& w : a.words)
            if (w.endS > a.phones[k].startS && w.startS < a.phones[end].endS)
                words += (words.empty() ? "" : " ") + w.word;
        out.warnings.push_back(src + ": the alignment is unsure from " + timeText(a.phones[k].startS) + " to " +
                               timeText(a.phones[end].endS) + (words.empty() ? std::string() : " (\"" + words + "\")"));
        k = end + 1;
    }
    return out;
}

// Seconds of speech in a signal's features (frames above the energy threshold of speechFrames).
double speechSeconds(const features::Features& f, const AlignerOptions& options) {
    const std::vector<uint8_t> speech = features::speechFrames(f);
    return double(std::count(speech.begin(), speech.end(), 1)) * options.hopS;
}

}  // namespace

Result<AlignedSpeech> alignSynthetic(const Audio& recording, const SpokenText& synthetic, const AlignerOptions& options,
                                     std::string_view sourceName) {
    std::string why;
    if (!options.isValid(&why)) return makeError("aligner: " + why);
    if (recording.samples.empty() || recording.sampleRate <= 0)
        return makeError(std::string(sourceName) + ": the recording is empty");
    const features::Features recF = features::computeFeatures(
        at16k(recording), featureOptions(options, recording.sampleRate, synthetic.audio.sampleRate));
    return alignWithFeatures(recording, recF, synthetic, options, sourceName);
}

Result<AlignedSpeech> alignTranscript(const Audio& recording, std::string_view text, Festival& festival,
                                      const AlignerOptions& options, std::string_view sourceName,
                                      std::string_view textSource) {
    std::string why;
    if (!options.isValid(&why)) return makeError("aligner: " + why);
    if (recording.samples.empty()) return makeError(std::string(sourceName) + ": the recording is empty");
    auto spoken = festival.say(text, textSource);
    if (!spoken) return spoken.error();
    // The recording's features, once: for its speaking rate here and for the warp.
    const features::FeatureOptions fo = featureOptions(options, recording.sampleRate, spoken->audio.sampleRate);
    const features::Features recF = features::computeFeatures(at16k(recording), fo);
    double stretch = 1;
    if (options.matchDurations) {
        // Festival speaks again at the recording's rate, so the warp's slope stays near 1, far
        // from its limits of 1/2 and 2.
        const double recorded = speechSeconds(recF, options),
                     synthetic = speechSeconds(features::computeFeatures(at16k(spoken->audio), fo), options);
        // Under a second of speech the ratio says little (a syllable's length is its own).
        if (recorded >= 1.0 && synthetic >= 1.0) {
            // People speak at 0.8-1.25 times Festival's rate, a teacher for learners at half of
            // it; beyond that the words are not the recording's.
            const double ratio = recorded / synthetic;
            if (ratio < options.minRateRatio || ratio > options.maxRateRatio) {
                char b[200];
                std::snprintf(b, sizeof b, "%.1f s of speech, and Festival says the text in %.1f s", recorded,
                              synthetic);
                return makeError(std::string(sourceName) + ": the recording does not match the text (it has " + b +
                                 "): is the transcript what was said?");
            }
            if (std::abs(ratio - 1) > 0.08) {
                Retiming retiming;
                retiming.durationStretch = ratio;
                auto again = festival.sayRetimed(text, retiming, textSource);
                if (!again) return again.error();
                spoken = std::move(again);
                stretch = ratio;
            }
        }
    }
    auto aligned = alignWithFeatures(recording, recF, *spoken, options, sourceName);
    if (!aligned) return aligned.error();
    aligned->durationStretch = stretch;
    for (const std::string& w : spoken->warnings) aligned->warnings.insert(aligned->warnings.begin(), w);
    return aligned;
}

}  // namespace labbra
