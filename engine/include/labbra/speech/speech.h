// Italian speech timing: the phone set, phone alignments (Festival, MBROLA, HTK, Praat), text for
// Festival (Latin-1), and 16-bit PCM WAV audio. Everything a talking head needs to know about *when*.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/util/result.h"

namespace labbra {

// ---- The Italian phone set (Festival's italian_phoneset.scm, docs/reference/italian.md section 7) ----

enum class PhoneClass : uint8_t { Pause, Vowel, Glide, Consonant };
// How the lips take part in a consonant (what coarticulation must respect).
enum class LipPlace : uint8_t { None, Bilabial, Labiodental, Postalveolar /* protruded ʃ tʃ dʒ */, Other };
// What the tongue does in a phone, as far as a viewer can see it through the open mouth (the tip
// of the apical /t d n l r/ shows behind the upper teeth when the jaw is open enough).
enum class TonguePlace : uint8_t {
    Free,          // the lips make the phone; the tongue goes where its neighbours take it
    Low,           // vowels and pauses: the tip rests behind the lower incisors
    Apical,        // t d n l r: the tip on the alveolar ridge
    Sibilant,      // s z ts dz: the tip close behind the upper incisors, grooved
    Postalveolar,  // ʃ ʒ tʃ dʒ: the blade raised, the tip back
    Palatal,       // ɲ ʎ j: the body on the hard palate, the tip down
    Velar,         // k g ŋ w: the back raised, out of sight
};

struct PhoneInfo {
    std::string_view festival;  // Festival's name: "a1", "E", "tS", "J", "#"
    std::string_view ipa;       // "ˈa", "ɛ", "tʃ", "ɲ", ""
    PhoneClass phoneClass = PhoneClass::Consonant;
    LipPlace lipPlace = LipPlace::Other;
    bool stressed = false;
    std::string_view target;  // the row of engine/data/italian/targets.csv that gives its lips
    TonguePlace tongue = TonguePlace::Free;
};

// Festival's 41 phones (stressed and unstressed vowels, glides, consonants, allophones
// ng and nf, the pause #) with their IPA, class and lip target.
std::span<const PhoneInfo> italianPhones();
const PhoneInfo* findPhone(std::string_view festivalName);

// A phone name as aligners write it, in Festival's names, SAMPA (X-SAMPA for Italian: "a", "E",
// "tS", "J", "L", stress as a leading '"' or a trailing '1', length as ':') or IPA ("ɛ", "tʃ",
// "ɲ", "ʎ", stress 'ˈ', length 'ː', tie bars allowed). Pauses: "#", "_", "sil", "sp", "pau",
// "<p:>", "" (an empty TextGrid interval). nullopt when the name is none of these.
struct CanonicalPhone {
    const PhoneInfo* info = nullptr;
    bool long_ = false;  // marked long (a geminate written once, "pː" / "p:")
};
std::optional<CanonicalPhone> canonicalPhone(std::string_view name);

// ---- Alignments ----

struct PhoneSegment {
    std::string phone;  // Festival's name
    double startS = 0, endS = 0;
};
struct WordSegment {
    std::string word;  // UTF-8
    double startS = 0, endS = 0;
};
struct Alignment {
    std::vector<PhoneSegment> phones;  // contiguous or with gaps (a gap is a pause)
    std::vector<WordSegment> words;    // optional
    double durationS() const { return phones.empty() ? 0.0 : phones.back().endS; }
};

enum class AlignmentFormat : uint8_t {
    FestivalSegs,  // utt.save.segs: '#' header line, then "END_S 100 PHONE" lines
    MbrolaPho,     // "PHONE DURATION_MS [POSITION% PITCH_HZ]..." lines, ';' comments
    HtkLab,        // "START END LABEL [SCORE]": integers in 100 ns units, or seconds with a decimal point
    TextGrid,      // Praat, long or short text format; the phone tier and (optionally) the word tier
};
// The format a file name implies (.segs, .pho, .lab / .rec, .TextGrid), or nullopt.
std::optional<AlignmentFormat> alignmentFormatFromPath(std::string_view path);

// Parses an alignment; phone names go through canonicalPhone. Errors name the source and the line
// (a malformed line, an unknown phone, times that go backwards or overlap).
Result<Alignment> parseAlignment(std::string_view text, std::string_view sourceName, AlignmentFormat format);

// A Praat TextGrid (long text format) with a "phones" tier (Festival names, pauses as empty
// intervals) and, when the alignment has words, a "words" tier; gaps become empty intervals, so
// both tiers cover [0, duration]. parseAlignment reads it back to the same phones and words. With
// one confidence per phone (the aligner's), a third tier "confidence" holds them on the phones'
// intervals.
std::string writeTextGrid(const Alignment& alignment, std::span<const double> phoneConfidence = {});

// ---- Text for Festival ----

struct FestivalText {
    std::string latin1;                 // what Festival reads
    std::vector<std::string> warnings;  // one per replaced character, naming it and where it was
};
// UTF-8 to Latin-1 keeping the accents that carry vowel quality (è -> E1, é -> e1). Typographic
// characters Festival cannot read are replaced with a warning (’ -> ', « » “ ” -> ", – — -> -,
// … -> ...), as are accented letters its Italian rules lack (â -> a). Anything else (symbols,
// emoji, other scripts, invalid UTF-8, control characters) is an error naming the character and
// its line and column. Empty or blank text is an error.
Result<FestivalText> toFestivalText(std::string_view utf8, std::string_view sourceName);
std::string latin1ToUtf8(std::string_view latin1);
// Splits Latin-1 text into utterances at sentence ends (. ! ? ; and blank lines), so a long text
// is synthesised sentence by sentence; a sentence longer than maxChars is split at a comma or a space.
std::vector<std::string> splitUtterances(std::string_view latin1, size_t maxChars = 300);

// ---- Audio ----

struct Audio {
    int sampleRate = 16000;
    std::vector<int16_t> samples;  // mono
    double durationS() const { return sampleRate > 0 ? double(samples.size()) / sampleRate : 0.0; }
};
// RIFF/WAVE: PCM of 8, 16, 24 or 32 bits or IEEE float (32 or 64), any rate and channel count
// (mixed down to mono, 16-bit). Errors name the source.
Result<Audio> parseWav(std::string_view bytes, std::string_view sourceName);
std::string wavBytes(const Audio& audio);

// Speech-shaped noise, the masker of a speech-in-noise test: stationary Gaussian noise whose
// spectrum is the long-term average spectrum of `speech` (every recording given, 64 ms Hann
// frames at half overlap, their power averaged), made by giving each frequency of one long
// inverse FFT that magnitude and a random phase. `length` samples (a power of two, 2^10-2^22) at
// the recordings' common rate, RMS 1, periodic: its end runs on into its start, so a window
// taken anywhere, wrapping around, has no seam. The same recordings and seed give the same noise.
// Errors: no recordings, recordings of different rates, no samples, silence only.
Result<std::vector<float>> speechShapedNoise(std::span<const Audio> speech, size_t length, uint64_t seed);

}  // namespace labbra
