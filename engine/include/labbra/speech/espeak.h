// espeak-ng as a third synthetic speaker for the alignment evaluation: a formant synthesiser with
// its own rules and timing, unrelated to Festival's diphones, so an aligner tuned on Festival is
// tested on speech it has never heard. The audio comes with a reference alignment in Festival's
// phone names, built from espeak's own phoneme and word events.
//
// What the reference is (measured on espeak-ng 1.51; the numbers are in espeak.cpp):
//   - espeak reports a stop or an affricate at its burst; its closure silence comes before the
//     event. The reference starts the stop at the closure onset: the start of the low-energy run
//     before the event (a word-initial stop: no earlier than the word's own event). Pauses and
//     word-initial phones after a silent gap are moved back the same way.
//   - A geminate stop, affricate or /s/ is one long phone ("pappa": p a1 p a, the second /p/ with
//     a long closure); other geminates come as two phones, as Festival writes them ("mamma").
//   - Stress comes from espeak's own transcription of the text (a1, E1...), as espeak says it in
//     context; where it cannot be matched to the events, vowels are unstressed and
//     SpokenText::warnings says so.
//   - A vowel after a nasal or a liquid starts where espeak reports it, after the consonant's
//     transition into the vowel: those boundaries lie 10-40 ms (median 15) after the nasal's
//     murmur gives way to the vowel, 10-50 ms (median 28) after /l/.
//   - Words are the text's whitespace-separated tokens as espeak read them, without the
//     punctuation after them ("pomodoro.", "l'acqua", "3,50": one word each); tokens espeak does
//     not speak have none.
//
// libespeak-ng keeps its state in process globals, so one Espeak exists at a time per process
// (start() fails while another is alive; a new one may start once it is gone) and say() must not
// be called from two threads at once. The library, once initialised, stays so until the process
// exits (espeak-ng 1.51 cannot be terminated and initialised again).
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "labbra/speech/festival.h"
#include "labbra/util/result.h"

namespace labbra {

struct EspeakOptions {
    std::string voice = "it";  // Italian, or a variant of it ("it+f3"): the phone names are Italian's
    int wordsPerMinute = 160;  // espeak's rate, 80-450
    int pitch = 50;            // espeak's base pitch, 0-100
    bool isValid(std::string* why) const;
};

class Espeak {
public:
    // Initialises libespeak-ng with the voice. Errors: the data or the voice missing (saying what
    // to install), or another Espeak alive in this process.
    static Result<std::unique_ptr<Espeak>> start(const EspeakOptions& options = {});
    ~Espeak();
    Espeak(const Espeak&) = delete;
    Espeak& operator=(const Espeak&) = delete;

    // Synthesises UTF-8 text (sourceName names it in errors). The alignment's phones are contiguous
    // and cover the whole audio (22,050 Hz); its words are the text's, as espeak split it. Empty
    // text, invalid UTF-8, control characters and phonemes without a Festival name are errors.
    // espeak's wave generator carries state from one utterance to the next: the same text twice
    // differs by a few samples, each time with its own exact alignment.
    Result<SpokenText> say(std::string_view utf8Text, std::string_view sourceName = "text");
    const EspeakOptions& options() const { return options_; }

private:
    Espeak() = default;
    EspeakOptions options_;
    int sampleRate_ = 0;
};

}  // namespace labbra
