// Festival's Italian voices as the engine's speech synthesiser: one Festival process serves many
// utterances (its start-up and voice loading take ~0.8 s), the text reaches it on its standard
// input as a Scheme string (never through a shell), and each utterance comes back as 16-bit audio
// with its phone and word segmentation.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/result.h"
#include "labbra/speech.h"

namespace labbra {

struct FestivalOptions {
    std::string voice = "pc";             // "pc" (male, festvox-itapc16k) or "lp" (female, festvox-italp16k)
    std::string festivalPath = "festival";
    double timeoutPerUtteranceS = 120.0;  // a stuck Festival is an error, never a hang
    size_t maxUtteranceChars = 300;       // longer sentences are split (splitUtterances)
    bool isValid(std::string* why) const;
};

struct SpokenText {
    Audio audio;                        // the whole text, utterance after utterance
    Alignment alignment;                // phones (Festival names) and words (UTF-8), on the audio's clock
    std::vector<std::string> warnings;  // characters replaced in the text
    int utterances = 0;
};

class Festival {
public:
    // Starts Festival with the voice. Errors say which package to install when Festival or the
    // voice is missing.
    static Result<std::unique_ptr<Festival>> start(const FestivalOptions& options = {});
    ~Festival();
    Festival(const Festival&) = delete;
    Festival& operator=(const Festival&) = delete;

    // Synthesises UTF-8 text (sourceName names it in errors: "text", a file name). Empty text,
    // characters that cannot be spoken and synthesis without audio are errors.
    Result<SpokenText> say(std::string_view utf8Text, std::string_view sourceName = "text");
    const FestivalOptions& options() const { return options_; }

private:
    Festival() = default;
    struct Process;
    std::unique_ptr<Process> process_;
    FestivalOptions options_;
    std::string workDir_;
};

}  // namespace labbra
