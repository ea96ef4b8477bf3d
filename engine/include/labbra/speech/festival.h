// Festival's Italian voices as the engine's speech synthesiser: one Festival process serves many
// utterances (its start-up and voice loading take ~0.8 s), the text reaches it on its standard
// input as a Scheme string (never through a shell), and each utterance comes back as 16-bit audio
// with its phone and word segmentation.
#pragma once

#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/speech/speech.h"
#include "labbra/util/result.h"

namespace labbra {

struct FestivalOptions {
    std::string voice = "pc";  // "pc" (male, festvox-itapc16k) or "lp" (female, festvox-italp16k)
    std::string festivalPath = "festival";
    double timeoutPerUtteranceS = 120.0;  // a stuck Festival is an error, never a hang
    size_t maxUtteranceChars = 300;       // longer sentences are split (splitUtterances)
    // Festival's Scheme heap, in cells. Its default (10 million) makes every Festival process
    // 330 MB; a million serve a 300-character utterance with the same audio, bit for bit, in
    // 80 MB (measured: docs/speech.md).
    long heapCells = 1'000'000;
    bool isValid(std::string* why) const;
};

struct SpokenText {
    Audio audio;                        // the whole text, utterance after utterance
    Alignment alignment;                // phones (Festival names) and words (UTF-8), on the audio's clock
    std::vector<std::string> warnings;  // characters replaced in the text
    int utterances = 0;
};

// How a synthetic test speaker departs from Festival's own timing (labbra evaluate alignment).
// The new durations are set inside Festival before its waveform is generated, so the audio has
// them and the returned alignment is exact ground truth. Counts run over the whole text, across
// utterances: the n-th non-pause segment is the n-th phone other than "#" of the returned
// alignment (inserted pauses not counted), the n-th word its n-th word.
struct Retiming {
    // Festival's Duration_Stretch for the whole text (0.25-4).
    double durationStretch = 1.0;
    // The n-th non-pause segment of the text lasts factor[n] times Festival's duration (missing: 1); 0.2-5.
    std::vector<double> phoneFactors;
    // A pause of this many seconds inserted after the n-th word (missing or 0: none); 0-3 s.
    std::vector<double> pauseAfterWordS;
    bool isValid(std::string* why) const;
};

// One syllable of a word given by its pronunciation: Festival phone names ("a1" is a stressed /a/).
struct Syllable {
    std::vector<std::string> phones;
    bool stressed = false;
};

class Festival {
public:
    // Starts Festival with the voice. Errors say which package to install when Festival or the
    // voice is missing.
    static Result<std::unique_ptr<Festival>> start(const FestivalOptions& options = {});
    // `given` when there is one (a host or a batch keeps its Festival), else one started into
    // `own` for the caller's scope.
    static Result<Festival*> givenOrStarted(Festival* given, std::unique_ptr<Festival>& own,
                                            const FestivalOptions& options);
    // One Festival per voice (a voice listed twice is started once), with the options' path.
    static Result<std::map<std::string, std::unique_ptr<Festival>>> startVoices(std::span<const std::string> voices,
                                                                                const FestivalOptions& options = {});
    ~Festival();
    Festival(const Festival&) = delete;
    Festival& operator=(const Festival&) = delete;

    // Synthesises UTF-8 text (sourceName names it in errors: "text", a file name). Empty text,
    // characters that cannot be spoken and synthesis without audio are errors.
    Result<SpokenText> say(std::string_view utf8Text, std::string_view sourceName = "text");
    // Synthesises one word given by its syllables (exactly one stressed), bypassing the spelling:
    // nonsense items such as /'aʎʎa/ for perception tests, timed by Festival's own duration model.
    // durationStretch > 1 speaks slower (Festival's Duration_Stretch, 0.25-4).
    Result<SpokenText> sayPronunciation(std::span<const Syllable> syllables, double durationStretch = 1.0);
    // The same with its timing changed inside Festival, as sayRetimed does: the phones of the
    // syllables, in order, are the non-pause segments of retiming.phoneFactors; the audio has the
    // new durations (a perception test's tokens vary as a speaker's repetitions do).
    Result<SpokenText> sayPronunciation(std::span<const Syllable> syllables, const Retiming& retiming);
    // say() with the timing changed: the stretch, then each segment's duration times its factor,
    // then a pause "#" of the given length after each chosen word (none where a pause follows the
    // word already, as at the end of an utterance). Factors other than 1 and pauses beyond the
    // text's segments or words are errors, as are values out of range.
    Result<SpokenText> sayRetimed(std::string_view utf8Text, const Retiming& retiming,
                                  std::string_view sourceName = "text");
    const FestivalOptions& options() const { return options_; }

private:
    Festival() = default;
    Result<SpokenText> speakText(std::string_view utf8Text, std::string_view sourceName, const Retiming* retiming);
    Status speakOne(const std::string& request, const std::string& shown, std::string_view sourceName, SpokenText& out);
    struct Process;
    std::unique_ptr<Process> process_;
    FestivalOptions options_;
    std::string workDir_;
};

}  // namespace labbra
