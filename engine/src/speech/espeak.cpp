// The espeak-ng client. Synthesis is synchronous: espeak_Synth returns when the whole text is
// spoken, having called the callback with each buffer of samples and the events (phonemes, words)
// inside it. The events carry the user_data pointer given to espeak_Synth, so the callback finds
// its collector there and needs no global of ours.
//
// Facts the reference alignment rests on, measured on Debian's espeak-ng 1.51 with the "it" voice
// at 160 words per minute (22,050 Hz), 5 ms energies around every event:
//   - A phoneme event comes where espeak's wave generator starts the phoneme's sound, after any
//     pause espeak puts before it. Stops and affricates get such a pause, their closure, and the
//     event is the burst: between a vowel and a voiceless stop there are 42-53 ms of digital
//     silence for a singleton ("topo", "dieci", "la casa"), 131-133 ms for a geminate ("pappa",
//     "tetto", "acqua", "pizza"), 42 ms after a nasal ("campo", "anche"). The closure belongs to
//     the stop: moved back, the stop starts where the sound before it ends (the 5 ms before the
//     new start 2-27 dB below that sound's peak, its first 10 ms at least 41 dB below).
//   - A voiced stop after a vowel gets its event at the closure onset, its voice bar (13-30 dB
//     below the vowel) after it: moved 0-3 ms. After a nasal ("banda", "ombra") 10 ms of silence.
//   - A word event comes before that closure: it is the word's acoustic start. After a pause the
//     closure is espeak's own, from the word event to the burst: 53 ms (p t k tS), 14 ms (b d g
//     dZ); word-initial fricatives get 13 ms of silence there too.
//   - Before the pause at a comma, the last vowel's event span ends with ~130 ms of digital
//     silence: the pause begins where the vowel's sound ends, not at the pause event.
//   - A vowel after a nasal or a liquid is reported after the consonant's transition into it
//     (espeak emits the event once the vowel's onset is synthesised): the level crosses halfway
//     from the murmur to the vowel 9-39 ms before the event after /m n/ (median 15), 10-50 ms
//     after /l/ (median 28). Left as espeak reports it.
//   - The same text spoken twice differs by a few samples (the wave generator's state carries
//     over), so tests compare structure and levels, not samples.
#include "labbra/speech/espeak.h"

#include <espeak-ng/espeak_ng.h>
#include <espeak-ng/speak_lib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <new>
#include <vector>

#include "util/options.h"
#include "util/text_tokens.h"

namespace labbra {

namespace fs = std::filesystem;

bool EspeakOptions::isValid(std::string* why) const {
    // The mnemonic table below is Italian's: another language's phonemes would have no name.
    const std::string_view v = voice;
    if (v != "it" && !(v.starts_with("it+") && v.size() > 3))
        return invalid(why, "voice must be 'it' or a variant of it ('it+f3'), not '" + voice + "'");
    for (char c : v)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '_' && c != '-')
            return invalid(why, "voice '" + voice + "' may hold only letters, digits, '+', '_' and '-'");
    if (wordsPerMinute < espeakRATE_MINIMUM || wordsPerMinute > espeakRATE_MAXIMUM)
        return invalid(why, "wordsPerMinute must be within 80-450, not " + std::to_string(wordsPerMinute));
    if (pitch < 0 || pitch > 100) return invalid(why, "pitch must be within 0-100, not " + std::to_string(pitch));
    return true;
}

namespace {

constexpr const char* kInstallHint = "Debian: apt-get install libespeak-ng1 espeak-ng-data";

// libespeak-ng's state (its voice, its callback, its wave generator) is the process's, so at
// most one Espeak may use it at a time, and the library is initialised once: espeak-ng 1.51
// cannot be terminated twice (after espeak_Terminate and espeak_Initialize again, the second
// espeak_Terminate waits forever for its own worker thread; measured), so it stays initialised
// until the process exits. What says so must be shared by every caller for the life of the
// process: a function-local static is the one place for it.
struct Library {
    std::mutex mutex;
    bool inUse = false;  // an Espeak is alive
    int sampleRate = 0;  // 0 until espeak_Initialize has succeeded
};

Library& library() {
    static Library shared;
    return shared;
}

// ---- espeak's Italian phonemes (every mnemonic the "it" voice emitted on varied Italian text,
// numbers, abbreviations, symbols and loanwords) and Festival's names for them ----

enum class Role : uint8_t {
    Phone,      // one Festival phone
    Diphthong,  // two Festival phones, festival then second, sharing the event's span
    Glide,      // a transition espeak inserts: part of the phone before it
    Onset,      // the vocalic onset of a tap in a cluster: part of the phone after it
};

struct Mnemonic {
    std::string_view espeak;
    std::string_view festival;  // unstressed; a stressed vowel gets Festival's "1"
    Role role = Role::Phone;
    std::string_view second = {};
};

constexpr Mnemonic kMnemonics[] = {
    {"a", "a"},
    {"e", "e"},
    {"E", "E"},
    {"i", "i"},
    {"I", "i"},  // espeak's reduced unstressed /i/ ("di", "amici")
    {"o", "o"},
    {"O", "O"},
    {"u", "u"},
    {"U", "u"},                         // reduced unstressed /u/ ("un", "autunno")
    {"aI", "a", Role::Diphthong, "i"},  // dictionary diphthongs: "zaino"
    {"eI", "e", Role::Diphthong, "i"},  // "dei", "quei"
    {"p", "p"},
    {"b", "b"},
    {"t", "t"},
    {"t[", "t"},  // a dental /t/ ("yacht")
    {"d", "d"},
    {"k", "k"},
    {"g", "g"},
    {"f", "f"},
    {"v", "v"},
    {"s", "s"},
    {"ss", "s"},  // a long /s/ as one phone ("bellissima", "spesso")
    {"z", "z"},
    {"S", "S"},
    {"Z", "Z"},  // loanwords ("garage")
    {"ts", "ts"},
    {"ts2", "ts"},  // the long /ts/ of "pizza", "tazza"
    {"dz", "dz"},
    {"tS", "tS"},
    {"dZ", "dZ"},
    {"m", "m"},
    {"n", "n"},
    {"n^", "J"},
    {"N", "ng"},  // /n/ before a velar ("lungo", "fango", "percento")
    {"l", "l"},
    {"l^", "L"},
    {"r", "r"},  // in loanwords read in another language ("Bordeaux")
    {"R", "r"},  // the trill between vowels ("mare")
    {"*", "r"},  // the tap ("zucchero", "tra")
    {"j", "j"},
    {"w", "w"},
    {"w2", "w"},              // "uomo", "acqua"
    {";", "", Role::Glide},   // the glide after /i/ before a vowel ("zio": dz i ; o)
    {"@-", "", Role::Onset},  // "tra": t @- * a
};

const Mnemonic* findMnemonic(std::string_view name) {
    for (const Mnemonic& m : kMnemonics)
        if (m.espeak == name) return &m;
    return nullptr;
}

bool isPause(std::string_view name) { return name.starts_with("_"); }
// "(en)", "(it)": espeak switching language for a loanword (its phonemes follow in that
// language's table and are named as in ours where they exist).
bool isLanguageSwitch(std::string_view name) { return name.starts_with("("); }
// A length mark ("u:") says nothing about the phone's name.
std::string_view withoutLength(std::string_view name) {
    while (name.size() > 1 && name.back() == ':') name.remove_suffix(1);
    return name;
}

bool isStop(std::string_view festival) {
    static constexpr std::string_view stops[] = {"p", "b", "t", "d", "k", "g", "ts", "dz", "tS", "dZ"};
    return std::find(std::begin(stops), std::end(stops), festival) != std::end(stops);
}

// ---- the callback ----

struct Event {
    bool word = false;
    long sample = 0;
    std::string name;                  // phonemes
    int textPosition = 0, length = 0;  // words: espeak counts characters (code points) from 1
};

struct Collector {
    int sampleRate = 22050;
    std::vector<int16_t> samples;
    std::vector<Event> events;
    bool failed = false;
};

int collect(short* wav, int count, espeak_EVENT* events) noexcept {
    Collector* c = events ? static_cast<Collector*>(events->user_data) : nullptr;
    if (!c) return 1;  // abort: not a synthesis of ours
    try {
        if (wav && count > 0) c->samples.insert(c->samples.end(), wav, wav + count);
        for (const espeak_EVENT* e = events; e->type != espeakEVENT_LIST_TERMINATED; ++e) {
            if (e->type != espeakEVENT_PHONEME && e->type != espeakEVENT_WORD) continue;
            Event ev;
            ev.word = e->type == espeakEVENT_WORD;
            // "sample" is the event's exact position (audio_position is the same in whole ms);
            // trusted where the two agree.
            ev.sample = e->sample;
            if (std::fabs(double(e->sample) * 1000.0 / c->sampleRate - e->audio_position) > 1.0)
                ev.sample = std::lround(double(e->audio_position) * c->sampleRate / 1000.0);
            if (ev.word) {
                ev.textPosition = e->text_position;
                ev.length = e->length;
            } else {
                ev.name.assign(e->id.string, strnlen(e->id.string, sizeof e->id.string));
            }
            c->events.push_back(std::move(ev));
        }
    } catch (const std::bad_alloc&) {
        c->failed = true;
        return 1;
    }
    return 0;
}

// ---- text ----

// The text's code points with their byte offsets (offsets has one more: the end). Invalid UTF-8
// and control characters (other than line breaks and tabs) are errors naming line and column.
struct TextIndex {
    std::vector<char32_t> chars;
    std::vector<size_t> offsets;
};

Result<TextIndex> indexText(std::string_view text, std::string_view source) {
    TextIndex index;
    size_t line = 1, column = 0, i = 0;
    auto where = [&] { return std::string(source) + ":" + std::to_string(line) + ":" + std::to_string(column) + ": "; };
    while (i < text.size()) {
        const labbra::text::Utf8Char u = labbra::text::decodeUtf8(text, i);
        ++column;
        if (!u.problem.empty()) return makeError(where() + u.problem);
        const char32_t c = u.code;
        const size_t n = u.length;
        if ((c < 0x20 && c != '\n' && c != '\t' && c != '\r') || (c >= 0x7F && c < 0xA0)) {
            char code[16];
            std::snprintf(code, sizeof code, "U+%04X", static_cast<unsigned>(c));
            return makeError(where() + "the control character " + code + " cannot be spoken");
        }
        if (c == '\n') {
            ++line;
            column = 0;
        }
        index.chars.push_back(c);
        index.offsets.push_back(i);
        i += n;
    }
    index.offsets.push_back(text.size());
    return index;
}

bool isSpace(char32_t c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == 0xA0 || (c >= 0x2000 && c <= 0x200A) ||
           c == 0x202F || c == 0x205F || c == 0x3000;
}
// Punctuation that may end a word in the text without being part of the word espeak spoke
// ("pomodoro." is the word "pomodoro").
bool isTrailingPunctuation(char32_t c) {
    return (c < 0x80 && std::strchr(".,;:!?\"')]}", int(c)) && c != 0) || c == 0xBB || (c >= 0x2018 && c <= 0x201F) ||
           c == 0x2026 || c == 0x2013 || c == 0x2014;
}

// espeak's own transcription of the text, phoneme by phoneme, with the primary stress it gives:
// the events carry no stress, espeak_TextToPhonemes does ("p|'a|p:|a"). Words are separated by
// spaces, phonemes by the '|' asked for; pauses ("_", "_:", "_!", "_|") may be glued to the next
// phoneme; "'" marks primary stress, "," secondary, ":" length.
struct Transcribed {
    std::string name;
    bool stressed = false;
};

std::vector<Transcribed> transcription(const std::string& text) {
    std::vector<Transcribed> out;
    const void* p = text.c_str();
    // Each call translates one clause; the bound only guards against a library that never ends.
    for (size_t calls = 0; p && calls <= text.size(); ++calls) {
        const char* clause = espeak_TextToPhonemes(&p, espeakCHARS_UTF8, '|' << 8);
        if (!clause) break;
        std::string_view s = clause;
        while (!s.empty()) {
            const size_t cut = s.find_first_of(" |");
            std::string_view t = s.substr(0, cut);
            s = cut == std::string_view::npos ? std::string_view() : s.substr(cut + 1);
            for (;;) {
                if (t.starts_with("_")) {
                    t.remove_prefix(1);
                    if (!t.empty() && std::strchr(":!;", t[0])) t.remove_prefix(1);
                } else if (t.starts_with("(") && t.find(')') != std::string_view::npos) {
                    t.remove_prefix(t.find(')') + 1);
                } else {
                    break;
                }
            }
            bool stressed = false;
            while (!t.empty() && std::strchr("',=%", t[0])) {
                stressed = stressed || t[0] == '\'';
                t.remove_prefix(1);
            }
            t = withoutLength(t);
            if (!t.empty()) out.push_back({std::string(t), stressed});
        }
    }
    return out;
}

// ---- the reference alignment ----

struct RawPhone {
    std::string name;  // espeak's mnemonic
    long start = 0, end = 0;
    int word = -1;           // index into the word events; -1 for pauses
    bool wordFirst = false;  // the first phone after its word's event
    long wordStart = 0;      // that event's sample
    bool stressed = false;
};

struct Segment {
    std::string phone;  // Festival's name
    long start = 0, end = 0;
    int word = -1;
    bool wordFirst = false;
    long wordStart = 0;
};

// Mean square level (dB) of samples [a, b), from prefix sums of squares.
struct Levels {
    std::vector<double> cumulative;  // cumulative[i]: sum of squares of samples [0, i)
    explicit Levels(const std::vector<int16_t>& samples) : cumulative(samples.size() + 1, 0.0) {
        for (size_t i = 0; i < samples.size(); ++i) cumulative[i + 1] = cumulative[i] + double(samples[i]) * samples[i];
    }
    double db(long a, long b) const {
        a = std::clamp<long>(a, 0, long(cumulative.size()) - 1);
        b = std::clamp<long>(b, 0, long(cumulative.size()) - 1);
        if (b <= a) return -100.0;
        return 10.0 * std::log10((cumulative[size_t(b)] - cumulative[size_t(a)]) / double(b - a) + 1e-10);
    }
    // The loudest window of the span, windows of `window` samples at steps of `step`.
    double peakDb(long a, long b, long window, long step) const {
        double peak = -100.0;
        for (long t = a; t + window <= b; t += step) peak = std::max(peak, db(t, t + window));
        return b - a < window ? db(a, b) : peak;
    }
};

// A stop's closure, a pause, or the silence before a word-initial phone: the low-energy run just
// before the event. The run is walked back in 1 ms steps while the 5 ms before it stays more than
// kClosureDropDb below the loudest 5 ms of the phone before (the last non-pause one); the onset is
// then placed at the sample after the last one louder than that level.
constexpr double kClosureDropDb = 30.0;
constexpr double kMinPhoneS = 0.010;  // the phone before keeps at least this much

void moveStartsBackOverSilence(std::vector<Segment>& segs, const std::vector<int16_t>& samples, int rate) {
    const Levels levels(samples);
    const long window = rate / 200, step = rate / 1000, minPhone = std::lround(kMinPhoneS * rate);
    const double wholePeak = levels.peakDb(0, long(samples.size()), window, step);
    for (size_t i = 1; i < segs.size(); ++i) {
        Segment& s = segs[i];
        Segment& before = segs[i - 1];
        if (!(isStop(s.phone) || s.phone == "#" || s.wordFirst)) continue;
        // A pause before may shrink to nothing (it is silence either way); a phone keeps kMinPhoneS.
        long limit = before.phone == "#" ? before.start : before.start + minPhone;
        if (s.wordFirst) limit = std::max(limit, s.wordStart);
        if (limit >= s.start) continue;
        double reference = wholePeak;
        for (size_t j = i; j-- > 0;)
            if (segs[j].phone != "#") {
                reference = levels.peakDb(segs[j].start, segs[j].end, window, step);
                break;
            }
        const double quiet = reference - kClosureDropDb;
        long t = s.start;
        while (t - step >= limit && levels.db(t - window, t) < quiet) t -= step;
        // Within the last window walked, the onset follows the last sample louder than the level.
        const double amplitude = std::sqrt(std::pow(10.0, quiet / 10.0));
        long onset = t;
        while (onset > std::max(limit, t - window) && std::abs(double(samples[size_t(onset - 1)])) <= amplitude)
            --onset;
        if (onset < s.start) {
            s.start = onset;
            before.end = onset;
        }
    }
}

}  // namespace

Result<std::unique_ptr<Espeak>> Espeak::start(const EspeakOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError("espeak-ng: " + why);
    Library& lib = library();
    const std::lock_guard<std::mutex> lock(lib.mutex);
    if (lib.inUse)
        return makeError(
            "espeak-ng: another Espeak is alive in this process (libespeak-ng keeps its state in "
            "globals: one at a time)");
    if (lib.sampleRate == 0) {
        // espeak_Initialize prints to stderr when its data is missing; finding the data first
        // keeps the library from printing and gives an error that says what to install.
        espeak_ng_InitializePath(nullptr);
        const char* data = nullptr;
        espeak_Info(&data);
        std::error_code ec;
        if (!data || !fs::exists(fs::path(data) / "phontab", ec) || !fs::exists(fs::path(data) / "it_dict", ec))
            return makeError(std::string("espeak-ng: its Italian data is not installed (looked in ") +
                             (data ? data : "?") + "; " + kInstallHint + ")");
        const int rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr,
                                           espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT);
        if (rate <= 0) return makeError(std::string("espeak-ng: cannot initialise (") + kInstallHint + ")");
        lib.sampleRate = rate;
    }
    espeak_SetSynthCallback(collect);
    if (espeak_SetVoiceByName(options.voice.c_str()) != EE_OK)
        return makeError("espeak-ng: there is no voice '" + options.voice + "' (" + kInstallHint + ")");
    if (espeak_SetParameter(espeakRATE, options.wordsPerMinute, 0) != EE_OK ||
        espeak_SetParameter(espeakPITCH, options.pitch, 0) != EE_OK)
        return makeError("espeak-ng: cannot set the rate and the pitch");
    std::unique_ptr<Espeak> e(new Espeak());
    e->options_ = options;
    e->sampleRate_ = lib.sampleRate;
    lib.inUse = true;
    return e;
}

Espeak::~Espeak() {
    Library& lib = library();
    const std::lock_guard<std::mutex> lock(lib.mutex);
    lib.inUse = false;
}

Result<SpokenText> Espeak::say(std::string_view utf8Text, std::string_view sourceName) {
    const std::string source(sourceName);
    auto index = indexText(utf8Text, sourceName);
    if (!index) return index.error();
    const std::vector<size_t>& offsets = index->offsets;
    if (utf8Text.find_first_not_of(" \t\r\n") == std::string_view::npos)
        return makeError(source + ": the text is empty (nothing to say)");
    const std::string text(utf8Text);

    const std::vector<Transcribed> transcribed = transcription(text);
    Collector collector;
    collector.sampleRate = sampleRate_;
    const espeak_ERROR synth =
        espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, nullptr, &collector);
    if (synth != EE_OK || collector.failed)
        return makeError(source + ": espeak-ng could not synthesise the text" +
                         (collector.failed ? " (out of memory)" : ""));
    if (collector.samples.empty()) return makeError(source + ": espeak-ng produced no audio");
    const long total = long(collector.samples.size());

    // The events as phones with their spans, each knowing its word.
    struct Word {
        int textPosition, length;
        long sample;
    };
    std::vector<Word> words;
    std::vector<RawPhone> raw;
    long pendingWord = -1;
    for (const Event& ev : collector.events) {
        const long at = std::clamp<long>(ev.sample, raw.empty() ? 0 : raw.back().start, total);
        if (ev.word) {
            words.push_back({ev.textPosition, ev.length, at});
            pendingWord = at;
            continue;
        }
        if (isLanguageSwitch(ev.name)) continue;
        RawPhone p;
        p.name = ev.name;
        p.start = at;
        if (!isPause(ev.name)) {
            p.word = int(words.size()) - 1;
            if (pendingWord >= 0) {
                p.wordFirst = true;
                p.wordStart = std::min(pendingWord, at);
                pendingWord = -1;
            }
        }
        raw.push_back(std::move(p));
    }
    for (size_t i = 0; i < raw.size(); ++i) raw[i].end = i + 1 < raw.size() ? raw[i + 1].start : total;

    SpokenText out;
    // Stress from the transcription, where it names the same phonemes in the same order.
    {
        std::vector<RawPhone*> spoken;
        for (RawPhone& p : raw)
            if (!isPause(p.name)) spoken.push_back(&p);
        bool same = spoken.size() == transcribed.size();
        for (size_t i = 0; same && i < spoken.size(); ++i) same = withoutLength(spoken[i]->name) == transcribed[i].name;
        if (same)
            for (size_t i = 0; i < spoken.size(); ++i) spoken[i]->stressed = transcribed[i].stressed;
        else
            out.warnings.push_back(source + ": espeak-ng's transcription does not match its phonemes (" +
                                   std::to_string(transcribed.size()) + " against " + std::to_string(spoken.size()) +
                                   "): the vowels are given unstressed");
    }

    // Festival's phones.
    std::vector<Segment> segs;
    auto push = [&](std::string phone, const RawPhone& p, long start, long end, bool first) {
        if (phone == "#" && !segs.empty() && segs.back().phone == "#") {
            segs.back().end = end;
            return;
        }
        segs.push_back({std::move(phone), start, end, p.word, first, p.wordStart});
    };
    for (size_t i = 0; i < raw.size(); ++i) {
        RawPhone& p = raw[i];
        if (isPause(p.name)) {
            push("#", p, p.start, p.end, false);
            continue;
        }
        const Mnemonic* m = findMnemonic(withoutLength(p.name));
        if (!m) {
            std::string word;
            if (p.word >= 0 && size_t(p.word) < words.size()) {
                const Word& w = words[size_t(p.word)];
                const size_t a = size_t(std::clamp(w.textPosition - 1, 0, int(offsets.size()) - 1));
                const size_t b = size_t(std::clamp(w.textPosition - 1 + w.length, 0, int(offsets.size()) - 1));
                word = " in '" + text.substr(offsets[a], offsets[b] - offsets[a]) + "'";
            }
            return makeError(source + ": espeak-ng's phoneme '" + p.name + "'" + word +
                             " has no Festival name (espeak read it as another language's sound)");
        }
        const bool canMergeBack = !segs.empty() && segs.back().phone != "#";
        if (m->role == Role::Onset && i + 1 < raw.size() && !isPause(raw[i + 1].name)) {
            // Part of the next phone: it starts here, and takes over being its word's first.
            raw[i + 1].start = p.start;
            if (p.wordFirst) {
                raw[i + 1].wordFirst = true;
                raw[i + 1].wordStart = p.wordStart;
            }
            continue;
        }
        if (m->role == Role::Glide || m->role == Role::Onset) {
            if (canMergeBack) {
                segs.back().end = p.end;
                continue;
            }
            push(m->role == Role::Glide ? "j" : "r", p, p.start, p.end, p.wordFirst);
            continue;
        }
        std::string name(m->festival);
        const PhoneInfo* info = findPhone(name);
        if (p.stressed && info && info->phoneClass == PhoneClass::Vowel) name += "1";
        if (m->role == Role::Diphthong) {
            const long middle = p.start + (p.end - p.start) / 2;
            push(name, p, p.start, middle, p.wordFirst);
            push(std::string(m->second), p, middle, p.end, false);
        } else {
            push(name, p, p.start, p.end, p.wordFirst);
        }
    }
    // Zero-length phones (espeak's "_|" and the like) go; a word's first passes it on.
    std::vector<Segment> kept;
    bool passFirst = false;
    long passStart = 0;
    for (Segment& s : segs) {
        if (s.end <= s.start) {
            if (s.wordFirst) {
                passFirst = true;
                passStart = s.wordStart;
            }
            continue;
        }
        if (passFirst && s.phone != "#") {
            s.wordFirst = true;
            s.wordStart = std::min(s.start, passStart);
            passFirst = false;
        }
        if (s.phone == "#" && !kept.empty() && kept.back().phone == "#")
            kept.back().end = s.end;
        else
            kept.push_back(std::move(s));
    }
    segs = std::move(kept);
    bool spoken = false;
    for (const Segment& s : segs) spoken = spoken || s.phone != "#";
    if (!spoken) return makeError(source + ": espeak-ng produced no phones (nothing to say)");
    // Silence before the first event is a pause (a first stop takes it back as its closure below).
    if (segs.front().start > 0) {
        Segment lead;
        lead.phone = "#";
        lead.end = segs.front().start;
        segs.insert(segs.begin(), lead);
    }
    moveStartsBackOverSilence(segs, collector.samples, sampleRate_);

    out.audio.sampleRate = sampleRate_;
    out.audio.samples = std::move(collector.samples);
    const double rate = sampleRate_;
    for (const Segment& s : segs)
        if (s.end > s.start) {
            if (!out.alignment.phones.empty() && s.phone == "#" && out.alignment.phones.back().phone == "#")
                out.alignment.phones.back().endS = s.end / rate;
            else
                out.alignment.phones.push_back({s.phone, s.start / rate, s.end / rate});
        }
    // Words: from their first phone's start to their last phone's end. espeak's word events
    // point into the text (characters from 1) but their lengths stop at an apostrophe ("l'acqua"
    // is one word of length 1) and a number read as several words gives several events in one
    // token ("3,50": three). So a word is the text's whitespace-separated token the event starts
    // in, events in the same token are one word, and punctuation after the last spoken character
    // is not part of it ("pomodoro." is "pomodoro").
    std::vector<long> wordStart(words.size(), -1), wordEnd(words.size(), -1);
    for (const Segment& s : segs)
        if (s.word >= 0 && size_t(s.word) < words.size() && s.phone != "#") {
            if (wordStart[size_t(s.word)] < 0) wordStart[size_t(s.word)] = s.start;
            wordEnd[size_t(s.word)] = s.end;
        }
    const std::vector<char32_t>& chars = index->chars;
    const size_t n = chars.size();
    size_t tokenEnd = 0, spokenEnd = 0, from = 0;  // of the word being built
    auto finishWord = [&] {
        size_t to = tokenEnd;
        while (to > spokenEnd && isTrailingPunctuation(chars[to - 1])) --to;
        out.alignment.words.back().word = text.substr(offsets[from], offsets[to] - offsets[from]);
    };
    for (size_t w = 0; w < words.size(); ++w) {
        if (wordStart[w] < 0) continue;  // a word espeak did not speak
        size_t at = size_t(std::clamp(words[w].textPosition - 1, 0, int(n)));
        const size_t extent = std::min(n, at + size_t(std::max(words[w].length, 1)));
        while (at < n && isSpace(chars[at])) ++at;
        if (!out.alignment.words.empty() && (at >= n || at < tokenEnd)) {
            // Inside the token of the word before (or past the text's end): the same word.
            out.alignment.words.back().endS = wordEnd[w] / rate;
            spokenEnd = std::max(spokenEnd, std::min(extent, tokenEnd));
            finishWord();
            continue;
        }
        if (at >= n)
            return makeError(source + ": espeak-ng reported a word outside the text (character " +
                             std::to_string(words[w].textPosition) + " of " + std::to_string(n) + ")");
        from = at;
        tokenEnd = at;
        while (tokenEnd < n && !isSpace(chars[tokenEnd])) ++tokenEnd;
        spokenEnd = std::clamp(extent, from + 1, tokenEnd);
        out.alignment.words.push_back({"", wordStart[w] / rate, wordEnd[w] / rate});
        finishWord();
    }
    out.utterances = 1;
    return out;
}

}  // namespace labbra
