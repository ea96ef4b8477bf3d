// The Festival client. Festival runs in --pipe mode on a socket pair (a dead Festival gives an
// error, not SIGPIPE); every request ends with a marker line that Festival flushes, so the client
// reads exactly one reply per request and never blocks beyond its timeout.
#include "labbra/speech/festival.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "util/options.h"
#include "util/subprocess.h"

namespace labbra {

namespace fs = std::filesystem;

bool FestivalOptions::isValid(std::string* why) const {
    if (voice != "pc" && voice != "lp")
        return invalid(why, "voice must be 'pc' (male) or 'lp' (female), not '" + voice + "'");
    if (festivalPath.empty()) return invalid(why, "festivalPath is empty");
    if (!(timeoutPerUtteranceS > 0)) return invalid(why, "timeoutPerUtteranceS must be positive");
    if (maxUtteranceChars < 20) return invalid(why, "maxUtteranceChars must be at least 20");
    if (heapCells < 200'000 || heapCells > 100'000'000)
        return invalid(why, "heapCells must be within 200,000-100,000,000");
    return true;
}

namespace {

// "retiming.phoneFactors[3] is 7": the messages about one entry of a list.
std::string retimingEntry(const char* list, size_t i, double value) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "retiming.%s[%zu] is %g", list, i, value);
    return buf;
}

}  // namespace

bool Retiming::isValid(std::string* why) const {
    if (!(durationStretch >= 0.25 && durationStretch <= 4.0))
        return invalid(why, "retiming.durationStretch must be within 0.25-4, not " + std::to_string(durationStretch));
    for (size_t i = 0; i < phoneFactors.size(); ++i)
        if (!(phoneFactors[i] >= 0.2 && phoneFactors[i] <= 5.0))
            return invalid(why, retimingEntry("phoneFactors", i, phoneFactors[i]) + ": a factor must be within 0.2-5");
    for (size_t i = 0; i < pauseAfterWordS.size(); ++i)
        if (!(pauseAfterWordS[i] >= 0.0 && pauseAfterWordS[i] <= 3.0))
            return invalid(why,
                           retimingEntry("pauseAfterWordS", i, pauseAfterWordS[i]) + ": a pause must be within 0-3 s");
    return true;
}

namespace {

constexpr const char* kInstallHint = "Debian: apt-get install festival festvox-itapc16k festvox-italp16k";

// Synthesises one utterance at a duration stretch (Festival's Duration_Stretch, 1 = its own
// rate), then writes its wave and a segment list: "P start end phone" for the
// Segment relation and "W start end word" for the Word relation. (Utterance Text ...) does not
// evaluate its argument, hence the eval (docs/reference/italian.md section 7).
//
// labbra-say-retimed runs the utterance type's modules one by one, as utt.synth does (hooks
// included), and changes the segments' ends between Duration and Int_Targets: the pitch targets
// and the diphone concatenation that follow read those ends, so the wave has the new durations.
// The module list is the voice's own (the Italian voices redefine Text with extra modules,
// italian_module_flush.scm), never a copy of it. Factors go to the non-pause segments in order,
// pauses to the words in order; the lists may be shorter than the utterance (missing: unchanged).
// A pause is inserted after the word's last segment as the Pauses module inserts its own
// (pauses.scm insert_pause), unless a pause follows already.
constexpr const char* kDefinitions = R"scm(
(define (labbra-write utt wavfile segfile)
  (let ((fd nil))
    (utt.save.wave utt wavfile 'riff)
    (set! fd (fopen segfile "w"))
    (mapcar (lambda (s) (format fd "P %f %f %s\n" (item.feat s "segment_start") (item.feat s "segment_end") (item.name s)))
            (utt.relation.items utt 'Segment))
    (mapcar (lambda (w) (format fd "W %f %f %s\n" (item.feat w "word_start") (item.feat w "word_end") (item.name w)))
            (utt.relation.items utt 'Word))
    (fclose fd)
    (format t "LABBRA-OK\n")))
(define (labbra-say text stretch wavfile segfile)
  (Parameter.set 'Duration_Stretch stretch)
  (let ((utt (eval (list 'Utterance 'Text text))))
    (utt.synth utt)
    (labbra-write utt wavfile segfile)))
(define (labbra-say-word syllables stretch wavfile segfile)
  (lex.add.entry (list "labbrastimolo" nil syllables))
  (labbra-say "labbrastimolo" stretch wavfile segfile))
(define (labbra-pause? seg) (string-equal (item.name seg) "#"))
(define (labbra-retime utt factors pauses)
  (mapcar (lambda (w)
            (let ((p (if pauses (car pauses) 0)) (syl (item.relation.daughtern w 'SylStructure)))
              (if pauses (set! pauses (cdr pauses)))
              (if (and (> p 0) syl (item.daughtern syl))
                  (item.set_feat (item.daughtern syl) "labbra_pause" p))))
          (utt.relation.items utt 'Word))
  (let ((old-end 0.0) (new-end 0.0))
    (mapcar (lambda (s)
              (let ((f 1.0) (end (item.feat s "end")) (p (item.feat s "labbra_pause")) (next (item.next s)))
                (if (and (not (labbra-pause? s)) factors)
                    (begin (set! f (car factors)) (set! factors (cdr factors))))
                (set! new-end (+ new-end (* f (- end old-end))))
                (set! old-end end)
                (item.set_feat s "end" new-end)
                (if (and (> p 0) (or (null next) (not (labbra-pause? next))))
                    (begin (set! new-end (+ new-end p))
                           (item.set_feat (item.relation.insert s 'Segment (list "#") 'after) "end" new-end)))))
            (utt.relation.items utt 'Segment)))
  utt)
(define (labbra-say-word-retimed syllables stretch factors pauses wavfile segfile)
  (lex.add.entry (list "labbrastimolo" nil syllables))
  (labbra-say-retimed "labbrastimolo" stretch factors pauses wavfile segfile))
(define (labbra-say-retimed text stretch factors pauses wavfile segfile)
  (Parameter.set 'Duration_Stretch stretch)
  (let ((utt (eval (list 'Utterance 'Text text))) (retimed nil))
    (set! utt (apply_hooks before_synth_hooks utt))
    (mapcar (lambda (module)
              (set! utt ((eval (car module)) utt))
              (if (eq? (car module) 'Duration)
                  (begin (set! utt (labbra-retime utt factors pauses)) (set! retimed t))))
            (cdr (assoc (utt.type utt) UttTypes)))
    (set! utt (apply_hooks after_synth_hooks utt))
    (if retimed
        (labbra-write utt wavfile segfile)
        (format t "the utterance type has no Duration module\n"))))
)scm";

// A Scheme string literal: only the quote and the backslash need escaping. Newlines become spaces.
std::string schemeString(std::string_view s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c == '\n' ? ' ' : c;
    }
    return out + "\"";
}

}  // namespace

struct Festival::Process {
    ChildProcess child;  // `festival --pipe`, talking over one socket
    int fd = -1;         // child.fd()
    std::string buffer;
    int requests = 0;

    ~Process() {
        if (fd >= 0) {
            (void)!::send(fd, "(quit)\n", 7, MSG_NOSIGNAL);
            ::shutdown(fd, SHUT_WR);
        }
        child.stop(0.5);  // a moment to quit on its own, then it is stopped
    }

    Status send(const std::string& s) {
        size_t done = 0;
        while (done < s.size()) {
            const ssize_t n = ::send(fd, s.data() + done, s.size() - done, MSG_NOSIGNAL);
            if (n < 0) {
                if (errno == EINTR) continue;
                return makeError("Festival stopped reading its input (it exited)");
            }
            done += static_cast<size_t>(n);
        }
        return {};
    }

    // Sends one request followed by an end marker; returns everything Festival printed before it.
    Result<std::string> request(const std::string& scheme, double timeoutS) {
        const std::string marker = "LABBRA-END-" + std::to_string(++requests);
        if (auto st = send(scheme + "\n(format t \"" + marker + "\\n\")(fflush nil)\n"); !st) return st.error();
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeoutS);
        for (;;) {
            if (const size_t at = buffer.find(marker + "\n"); at != std::string::npos) {
                std::string out = buffer.substr(0, at);
                buffer.erase(0, at + marker.size() + 1);
                return out;
            }
            const auto left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
            if (left <= 0) return makeError("Festival did not answer within " + std::to_string(int(timeoutS)) + " s");
            pollfd p{fd, POLLIN, 0};
            const int r = ::poll(&p, 1, static_cast<int>(std::min(left * 1000.0, 1000.0)) + 1);
            if (r < 0 && errno != EINTR) return makeError("waiting for Festival failed");
            if (r <= 0) continue;
            char chunk[4096];
            const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
            if (n <= 0) {
                std::string said = buffer;
                if (said.size() > 400) said = "..." + said.substr(said.size() - 400);
                return makeError("Festival exited unexpectedly" + (said.empty() ? std::string() : ": " + said));
            }
            buffer.append(chunk, static_cast<size_t>(n));
            if (buffer.size() > (64u << 20)) return makeError("Festival printed more than 64 MiB");
        }
    }
};

Result<std::unique_ptr<Festival>> Festival::start(const FestivalOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError("festival: " + why);
    std::unique_ptr<Festival> f(new Festival());
    f->options_ = options;
    // A private working directory for the waves and segment lists.
    std::error_code ec;
    std::string templ = (fs::temp_directory_path(ec) / "labbra-festival-XXXXXX").string();
    if (ec || !::mkdtemp(templ.data())) return makeError("festival: cannot create a temporary directory");
    f->workDir_ = templ;

    auto child = ChildProcess::start({options.festivalPath, "--heap", std::to_string(options.heapCells), "--pipe"},
                                     ChildStreams::SharedSocket);
    if (!child)
        return makeError("festival: cannot start '" + options.festivalPath + "' (" + child.error().message +
                         "): Festival is not installed (" + kInstallHint + ")");
    auto process = std::make_unique<Process>();
    process->child = std::move(child.value());
    process->fd = process->child.fd();
    auto reply = process->request(
        std::string(kDefinitions) + "\n(voice_" + options.voice + "_diphone)\n(format t \"LABBRA-VOICE\\n\")", 60.0);
    if (!reply) return makeError("festival: " + reply.error().message + " (" + kInstallHint + ")");
    if (reply->find("LABBRA-VOICE") == std::string::npos || reply->find("SIOD ERROR") != std::string::npos) {
        const std::string pkg = options.voice == "pc" ? "festvox-itapc16k" : "festvox-italp16k";
        return makeError("festival: the Italian voice '" + options.voice + "' (voice_" + options.voice +
                         "_diphone) is not installed (Debian: apt-get install " + pkg + ")");
    }
    f->process_ = std::move(process);
    return f;
}

Result<Festival*> Festival::givenOrStarted(Festival* given, std::unique_ptr<Festival>& own,
                                           const FestivalOptions& options) {
    if (given) return given;
    auto started = start(options);
    if (!started) return started.error();
    own = std::move(started.value());
    return own.get();
}

Result<std::map<std::string, std::unique_ptr<Festival>>> Festival::startVoices(std::span<const std::string> voices,
                                                                               const FestivalOptions& options) {
    std::map<std::string, std::unique_ptr<Festival>> out;
    for (const std::string& voice : voices) {
        if (out.count(voice)) continue;
        FestivalOptions o = options;
        o.voice = voice;
        auto f = start(o);
        if (!f) return f.error();
        out[voice] = std::move(f.value());
    }
    return out;
}

Festival::~Festival() {
    process_.reset();
    std::error_code ec;
    if (!workDir_.empty()) fs::remove_all(workDir_, ec);
}

namespace {

Result<std::string> readWhole(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return makeError("cannot read " + path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// The segment list labbra-say writes (our own format, from our own Scheme).
Status appendSegments(std::string_view text, double offsetS, Alignment& out, std::string_view utterance) {
    std::istringstream in{std::string(text)};
    std::string kind, name;
    double s = 0, e = 0;
    while (in >> kind >> s >> e >> name) {
        if (!std::isfinite(s) || !std::isfinite(e) || e < s)
            return makeError("Festival returned a malformed segment for '" + std::string(utterance) + "'");
        if (kind == "P") {
            auto c = canonicalPhone(name);
            if (!c)
                return makeError("Festival returned the unknown phone '" + name + "' for '" + std::string(utterance) +
                                 "'");
            std::string phone(c->info->festival);
            if (phone == "#" && !out.phones.empty() && out.phones.back().phone == "#")
                out.phones.back().endS = offsetS + e;
            else
                out.phones.push_back({phone, offsetS + s, offsetS + e});
        } else if (kind == "W") {
            out.words.push_back({latin1ToUtf8(name), offsetS + s, offsetS + e});
        }
    }
    return {};
}

}  // namespace

Status Festival::speakOne(const std::string& request, const std::string& shown, std::string_view sourceName,
                          SpokenText& out) {
    const std::string wav = (fs::path(workDir_) / "utterance.wav").string();
    const std::string segs = (fs::path(workDir_) / "utterance.segs").string();
    std::error_code ec;
    fs::remove(wav, ec);
    fs::remove(segs, ec);
    auto reply = process_->request("(" + request + " " + schemeString(wav) + " " + schemeString(segs) + ")",
                                   options_.timeoutPerUtteranceS);
    if (!reply) return makeError("festival: " + reply.error().message);
    if (reply->find("LABBRA-OK") == std::string::npos) {
        std::string said = *reply;
        while (!said.empty() && (said.back() == '\n' || said.back() == ' ')) said.pop_back();
        if (said.size() > 300) said = said.substr(0, 300) + "...";
        return makeError(std::string(sourceName) + ": Festival could not say '" + shown + "'" +
                         (said.empty() ? std::string() : ": " + latin1ToUtf8(said)));
    }
    auto bytes = readWhole(wav);
    if (!bytes) return makeError(std::string(sourceName) + ": synthesis of '" + shown + "' produced no audio");
    auto audio = parseWav(*bytes, "Festival's wave");
    if (!audio || audio->samples.empty())
        return makeError(std::string(sourceName) + ": synthesis of '" + shown + "' produced no audio");
    if (out.audio.samples.empty()) out.audio.sampleRate = audio->sampleRate;
    if (audio->sampleRate != out.audio.sampleRate) return makeError("festival: the voice changed its sample rate");
    const double offset = out.audio.durationS();
    auto segText = readWhole(segs);
    if (!segText) return makeError(std::string(sourceName) + ": synthesis of '" + shown + "' produced no segmentation");
    if (auto st = appendSegments(*segText, offset, out.alignment, shown); !st) return st.error();
    out.audio.samples.insert(out.audio.samples.end(), audio->samples.begin(), audio->samples.end());
    // The wave runs a little past the last segment: the final pause takes it up, so the
    // phones and the audio share one clock and one duration.
    const double end = out.audio.durationS();
    if (!out.alignment.phones.empty()) {
        if (out.alignment.phones.back().phone == "#")
            out.alignment.phones.back().endS = end;
        else
            out.alignment.phones.push_back({"#", out.alignment.phones.back().endS, end});
    }
    ++out.utterances;
    return {};
}

namespace {

// A Scheme list of numbers, list[from, to), each as %.6f (the values are checked finite first).
std::string schemeNumbers(const std::vector<double>& list, size_t from, size_t to) {
    std::string out = "'(";
    char buf[32];
    for (size_t i = from; i < to; ++i) {
        std::snprintf(buf, sizeof buf, "%.6f ", list[i]);
        out += buf;
    }
    return out + ")";
}

// One past the last entry that changes anything (a factor other than 1, a pause above 0): what
// is after it need not reach Festival.
size_t activeLength(const std::vector<double>& list, double neutral) {
    size_t n = list.size();
    while (n > 0 && list[n - 1] == neutral) --n;
    return n;
}

}  // namespace

Result<SpokenText> Festival::speakText(std::string_view utf8Text, std::string_view sourceName,
                                       const Retiming* retiming) {
    auto text = toFestivalText(utf8Text, sourceName);
    if (!text) return text.error();
    SpokenText out;
    out.warnings = text->warnings;
    const std::vector<std::string> utterances = splitUtterances(text->latin1, options_.maxUtteranceChars);
    if (utterances.empty()) return makeError(std::string(sourceName) + ": the text is empty (nothing to say)");
    const size_t factorsActive = retiming ? activeLength(retiming->phoneFactors, 1.0) : 0;
    const size_t pausesActive = retiming ? activeLength(retiming->pauseAfterWordS, 0.0) : 0;
    size_t segmentsDone = 0, wordsDone = 0;  // over the whole text, so far
    for (const std::string& u : utterances) {
        const std::string shown = latin1ToUtf8(u.size() > 60 ? u.substr(0, 57) + "..." : u);
        std::string request;
        if (!retiming) {
            request = "labbra-say " + schemeString(u) + " 1.0";
        } else {
            char stretch[32];
            std::snprintf(stretch, sizeof stretch, "%.6f", retiming->durationStretch);
            request = "labbra-say-retimed " + schemeString(u) + " " + stretch + " " +
                      schemeNumbers(retiming->phoneFactors, std::min(segmentsDone, factorsActive), factorsActive) +
                      " " + schemeNumbers(retiming->pauseAfterWordS, std::min(wordsDone, pausesActive), pausesActive);
        }
        const size_t phonesBefore = out.alignment.phones.size(), wordsBefore = out.alignment.words.size();
        if (auto st = speakOne(request, shown, sourceName, out); !st) return st.error();
        // Consecutive pauses merge into the last one, so the phones other than "#" from
        // phonesBefore on are this utterance's non-pause segments, the ones its factors went to.
        segmentsDone +=
            size_t(std::count_if(out.alignment.phones.begin() + std::ptrdiff_t(phonesBefore),
                                 out.alignment.phones.end(), [](const PhoneSegment& p) { return p.phone != "#"; }));
        wordsDone += out.alignment.words.size() - wordsBefore;
    }
    bool spoken = false;
    for (const PhoneSegment& p : out.alignment.phones) spoken = spoken || p.phone != "#";
    if (!spoken) return makeError(std::string(sourceName) + ": Festival produced no phones (nothing to say)");
    // An entry for a segment or a word the text does not have is a mistake in counting, never
    // silently dropped: the alignment would not be what the caller asked for.
    if (factorsActive > segmentsDone)
        return makeError(std::string(sourceName) + ": " +
                         retimingEntry("phoneFactors", factorsActive - 1, retiming->phoneFactors[factorsActive - 1]) +
                         ", but the text has only " + std::to_string(segmentsDone) + " non-pause segments");
    if (pausesActive > wordsDone)
        return makeError(
            std::string(sourceName) + ": " +
            retimingEntry("pauseAfterWordS", pausesActive - 1, retiming->pauseAfterWordS[pausesActive - 1]) +
            ", but the text has only " + std::to_string(wordsDone) + " words");
    return out;
}

Result<SpokenText> Festival::say(std::string_view utf8Text, std::string_view sourceName) {
    return speakText(utf8Text, sourceName, nullptr);
}

Result<SpokenText> Festival::sayRetimed(std::string_view utf8Text, const Retiming& retiming,
                                        std::string_view sourceName) {
    std::string why;
    if (!retiming.isValid(&why)) return makeError("festival: " + why);
    return speakText(utf8Text, sourceName, &retiming);
}

Result<SpokenText> Festival::sayPronunciation(std::span<const Syllable> syllables, double durationStretch) {
    Retiming retiming;
    retiming.durationStretch = durationStretch;
    return sayPronunciation(syllables, retiming);
}

Result<SpokenText> Festival::sayPronunciation(std::span<const Syllable> syllables, const Retiming& retiming) {
    if (syllables.empty()) return makeError("festival: a pronunciation needs at least one syllable");
    std::string why;
    if (!retiming.isValid(&why)) return makeError("festival: " + why);
    // Festival's lexical entry: (("p" "a") 1) per syllable, phones as symbols. Every name is checked
    // against the phone set first, so nothing but known phones reaches the Scheme reader.
    std::string entry = "'(", shown = "/";
    int stressed = 0;
    size_t phones = 0;
    for (const Syllable& syllable : syllables) {
        if (syllable.phones.empty()) return makeError("festival: a syllable of the pronunciation is empty");
        entry += "((";
        for (const std::string& phone : syllable.phones) {
            const PhoneInfo* info = findPhone(phone);
            if (!info || info->phoneClass == PhoneClass::Pause)
                return makeError("festival: '" + phone + "' is not a phone of the Italian phone set");
            entry += phone + " ";
            shown += phone;
            ++phones;
        }
        entry += syllable.stressed ? ") 1)" : ") 0)";
        shown += syllable.stressed ? "'." : ".";
        stressed += syllable.stressed;
    }
    if (stressed != 1)
        return makeError("festival: a pronunciation has exactly one stressed syllable, not " +
                         std::to_string(stressed));
    shown.back() = '/';
    entry += ")";
    const size_t factorsActive = activeLength(retiming.phoneFactors, 1.0);
    const size_t pausesActive = activeLength(retiming.pauseAfterWordS, 0.0);
    if (factorsActive > phones)
        return makeError(
            "festival: " + retimingEntry("phoneFactors", factorsActive - 1, retiming.phoneFactors[factorsActive - 1]) +
            ", but " + shown + " has only " + std::to_string(phones) + " phones");
    if (pausesActive > 1)
        return makeError(
            "festival: " +
            retimingEntry("pauseAfterWordS", pausesActive - 1, retiming.pauseAfterWordS[pausesActive - 1]) +
            ", but a pronunciation is one word");
    SpokenText out;
    char stretch[32];
    std::snprintf(stretch, sizeof stretch, "%.6f", retiming.durationStretch);
    std::string request;
    if (factorsActive == 0 && pausesActive == 0)
        request = "labbra-say-word " + entry + " " + stretch;
    else
        request = "labbra-say-word-retimed " + entry + " " + stretch + " " +
                  schemeNumbers(retiming.phoneFactors, 0, factorsActive) + " " +
                  schemeNumbers(retiming.pauseAfterWordS, 0, pausesActive);
    if (auto st = speakOne(request, shown, "pronunciation", out); !st) return st.error();
    return out;
}

}  // namespace labbra
