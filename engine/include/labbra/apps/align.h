// A recording and its transcript -> its phones and words (`labbra align`), and the aligner's
// measured accuracy on speech whose phone boundaries are known (`labbra evaluate alignment`).
// The aligner itself is speech/aligner.h; docs/speech.md ("Your own recording") has the method
// and the measured table.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "labbra/speech/aligner.h"
#include "labbra/speech/festival.h"
#include "labbra/speech/speech.h"
#include "labbra/util/result.h"

namespace labbra {

// ---- labbra align ----

struct AlignOptions {
    std::string recordingPath;  // WAV: any PCM or float format, rate and channel count
    std::string text;           // its transcript (UTF-8)
    std::string textSource = "text";
    FestivalOptions festival;  // the voice whose rendition is warped onto the recording
    AlignerOptions aligner;
    std::string textGridPath;  // phones, words and confidence tiers (Praat TextGrid)
    bool isValid(std::string* why) const;
};

struct AlignSummary {
    Alignment alignment;
    std::vector<double> phoneConfidence;
    double match = 0;
    int unsurePhones = 0;
    double durationStretch = 1, frequencyWarp = 1;
    double audioS = 0, wallS = 0;
    std::vector<std::string> warnings;
    std::vector<std::string> written;
    std::string briefReport() const;
};

// With `festival` null a Festival process is started for the call.
Result<AlignSummary> alignRecording(const AlignOptions& options, Festival* festival = nullptr);

// What `labbra align` and `say --audio` share: the WAV at recordingPath read and aligned with its
// text (options' recording, text, voice and aligner; the TextGrid is not written).
struct AlignedRecording {
    Audio audio;
    AlignedSpeech aligned;
};
Result<AlignedRecording> readAndAlign(const AlignOptions& options, Festival* festival = nullptr);

// ---- labbra evaluate alignment ----

struct AlignmentEvaluationOptions {
    // The test speakers: Festival's voices made to differ the way people do (each phone's
    // duration times a factor in 1 +- phoneJitter, the whole sentence at a rate in
    // [minRate, maxRate], a pause of minPauseS-maxPauseS at a word boundary with pauseChance),
    // and espeak-ng, an unrelated synthesiser with its own timing and timbre. All seeded.
    int sentences = 24;  // of the built-in set (at most its size)
    uint32_t seed = 1;
    double phoneJitter = 0.30;
    double minRate = 0.8, maxRate = 1.25;
    double pauseChance = 0.15;
    double minPauseS = 0.15, maxPauseS = 0.6;
    double noiseSnrDb = 20.0;
    double reverbRt60S = 0.5;
    // Conditions to run; empty: all of cross_speaker_clean, cross_speaker_noise, cross_speaker_reverb,
    // espeak_clean (and corpus when corpusDirectory is given).
    std::vector<std::string> conditions;
    std::string corpusDirectory;  // NAME.wav + NAME.TextGrid pairs (the text: NAME.txt, else the words tier)
    AlignerOptions aligner;
    std::string festivalPath = "festival";
    std::string reportPath;  // JSON
    std::function<void(const std::string& condition, int done, int total)> onProgress;
    bool isValid(std::string* why) const;
};

struct BoundaryErrors {
    int boundaries = 0;  // matched phone boundaries compared
    double medianMs = 0, p90Ms = 0;
    double within40Ms = 0;      // share within 40 ms (one frame at 25 fps)
    double bilabialInside = 0;  // share of /p b m/ whose aligned middle falls inside the true segment
    int bilabials = 0;
};

struct AlignmentConditionReport {
    std::string name;
    std::string description;
    int items = 0;
    BoundaryErrors aligner, baseline;  // the baseline stretches Festival's timing over the speech span
    double medianImprovement = 0;      // 1 - aligner median / baseline median
    int rejected = 0;                  // items the aligner refused (their transcript is right)
    int wrongTranscripts = 0;          // each item again with another item's transcript...
    int wrongTranscriptsRejected = 0;  // ...refused as not matching
    int wrongTranscriptsFlagged = 0;   // ...refused, or aligned with a warning that it is unsure
    int warned = 0;                    // items with the right transcript that drew such a warning
    double secondsAligned = 0, wallS = 0;
};

struct AlignmentEvaluationReport {
    std::vector<AlignmentConditionReport> conditions;
    std::vector<std::string> warnings;  // items that could not be aligned, and why
    double wallS = 0;
    std::string json() const;
    std::string briefReport() const;
};

Result<AlignmentEvaluationReport> evaluateAlignment(const AlignmentEvaluationOptions& options);

// The boundary errors of an alignment against a reference whose phone names may differ (another
// synthesiser, another labeller): both phone sequences (pauses out, geminates merged) are matched
// by edit distance, identical phones or two vowels pairing up; each matched phone's start, and
// its end before a pause, are compared. Exposed for tests and for corpora.
struct BoundaryComparison {
    std::vector<double> errorsS;  // absolute, one per compared boundary
    int bilabials = 0, bilabialsInside = 0;
    int referencePhones = 0, matchedPhones = 0;
};
BoundaryComparison compareBoundaries(const Alignment& reference, const Alignment& hypothesis);

}  // namespace labbra
