// Forced alignment without an acoustic model: a recording and its transcript -> the phones on
// the recording's clock. Festival says the transcript (its phones and its audio); both signals
// become MFCCs with deltas, normalised per utterance; dynamic time warping with slope limits
// (1/2 to 2) in a band, coarse then fine, maps the synthetic voice's frames onto the recording's;
// Festival's phone boundaries follow the warp. Pauses are free to stretch or vanish: Festival's
// own, and an optional one at every word boundary, so a speaker who pauses where Festival does
// not (or the reverse) costs nothing. docs/speech.md ("Your own recording") has the method and
// its measured accuracy.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "labbra/speech/festival.h"
#include "labbra/speech/speech.h"
#include "labbra/util/result.h"

namespace labbra {

struct AlignerOptions {
    double hopS = 0.005;                     // the fine frame step (boundaries are this precise)
    double windowS = 0.025;                  // the analysis window
    double coarseHopS = 0.04;                // the first pass over long recordings
    double refineRadiusS = 0.15;             // the fine pass looks this far from the coarse path
    double bandFraction = 0.25;              // how far from the speech-proportional line the warp may go, of the speech
    double minBandS = 0.5, maxBandS = 15.0;  // ... bounded in seconds
    long maxDirectCells = 30'000'000;        // below this many cells the fine pass runs alone, in the band
    double minPauseS = 0.06;                 // a pause the speaker makes at a word boundary, written if longer
    double unsureBelow = 0.25;               // stretches of phones less confident than this are reported...
    double unsureMinS = 0.5;                 // ...when they last this long
    double minMatch = 0.08;  // an overall match below this: the transcript is not what was said (an error)
    double poorMatch = 0.3;  // below this: a warning that it may not be
    // The recording's speech (pauses left out) against Festival's rendition of the text, in
    // seconds: outside these ratios the transcript is not what was said (an error).
    double minRateRatio = 0.55, maxRateRatio = 2.2;
    bool matchDurations = true;  // Festival speaks at the recording's rate (a second synthesis)
    // Festival's voice is heard through each of these filter-bank warps and the best fitting one
    // is kept (vocal-tract length normalisation: other speakers have other formants).
    std::vector<double> frequencyWarps{0.82, 0.88, 0.94, 1.0, 1.06, 1.12, 1.18};
    bool isValid(std::string* why) const;
};

struct AlignedSpeech {
    Alignment alignment;                  // phones (Festival names, "#" pauses) and words, recording clock
    std::vector<double> phoneConfidence;  // one per alignment.phones, 0-1
    int unsurePhones = 0;                 // speech phones under options.unsureBelow
    double match = 0;                     // 0 (unrelated) - 1; how well the recording matched
    double durationStretch = 1;           // Festival's rate used for the template
    double frequencyWarp = 1;             // the filter-bank warp that fitted Festival's voice best
    std::vector<std::string> warnings;    // unsure stretches, with their words and times
};

// Aligns a synthetic rendition (audio and its phones and words, e.g. Festival::say) with a
// recording of the same words. Errors: an empty or silent recording, a transcript whose match is
// below options.minMatch; sourceName names the recording in them.
Result<AlignedSpeech> alignSynthetic(const Audio& recording, const SpokenText& synthetic, const AlignerOptions& options,
                                     std::string_view sourceName);

// The whole job: Festival says the text (UTF-8; textSource names it), once more at the
// recording's speaking rate when options.matchDurations, and alignSynthetic maps it.
Result<AlignedSpeech> alignTranscript(const Audio& recording, std::string_view text, Festival& festival,
                                      const AlignerOptions& options, std::string_view sourceName,
                                      std::string_view textSource = "text");

// The baseline an aligner has to beat: the synthetic timing stretched linearly onto the
// recording's speech span (first to last frame of speech by energy).
Alignment linearAlignment(const Audio& recording, const SpokenText& synthetic);

}  // namespace labbra
