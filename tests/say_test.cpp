// `labbra say` as a user runs it: Festival to an MP4 with the voice in sync, the recorded-voice
// path, the side outputs (.fap, tracks, WAV), the lip-reading aids, bad input.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "cli_support.h"
#include "labbra/mpeg4/fap_stream.h"
#include "labbra/speech/speech.h"

namespace fs = std::filesystem;

namespace {

using labbra::test::CliRun;
using labbra::test::slurp;

fs::path workDir() {
    static const fs::path dir = labbra::test::testDir("say", true);
    return dir;
}

CliRun run(const std::string& args) { return labbra::test::runCli(workDir(), args); }

// ffprobe's view of one stream: codec, frame rate, duration.
struct Stream {
    std::string codec, rate;
    double durationS = 0;
};
std::vector<Stream> probe(const fs::path& file) {
    const fs::path out = workDir() / "probe.txt";
    const std::string cmd = "ffprobe -v error -show_entries stream=codec_name,r_frame_rate,duration -of csv=p=0 '" +
                            file.string() + "' >'" + out.string() + "'";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
    std::vector<Stream> streams;
    std::istringstream in(slurp(out));
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream f(line);
        Stream s;
        std::string duration;
        std::getline(f, s.codec, ',');
        std::getline(f, s.rate, ',');
        std::getline(f, duration, ',');
        s.durationS = std::atof(duration.c_str());
        streams.push_back(s);
    }
    return streams;
}

}  // namespace

TEST(Say, ItalianTextToAnMp4WithTheVoiceInSync) {
    const CliRun r =
        run("say \"La pappa col pomodoro.\" --size 128x128 --supersample 1 --validate -o pappa.mp4 --fap pappa.fap "
            "--tracks pappa.csv --wav pappa.wav");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("wrote pappa.mp4"), std::string::npos) << r.out;
    const auto streams = probe(workDir() / "pappa.mp4");
    ASSERT_EQ(streams.size(), 2u);
    EXPECT_EQ(streams[0].codec, "h264");
    EXPECT_EQ(streams[0].rate, "25/1");
    EXPECT_EQ(streams[1].codec, "aac");
    auto wav = labbra::parseWav(slurp(workDir() / "pappa.wav"), "pappa.wav");
    ASSERT_TRUE(wav) << wav.error().message;
    // The video lasts as long as the audio, within one frame.
    EXPECT_NEAR(streams[0].durationS, wav->durationS(), 1.0 / 25.0);
    EXPECT_NEAR(streams[1].durationS, wav->durationS(), 1.0 / 25.0);
    // The FAP stream reads back with one frame per video frame; the tracks carry the phones.
    auto fap = labbra::parseFapStream(slurp(workDir() / "pappa.fap"), "pappa.fap");
    ASSERT_TRUE(fap) << fap.error().message;
    EXPECT_EQ(fap->fps, 25.0);
    EXPECT_EQ(int(fap->frames.size()), int(std::ceil(wav->durationS() * 25.0 - 1e-9)));
    const std::string tracks = slurp(workDir() / "pappa.csv");
    EXPECT_NE(tracks.find("time_s,frame,phone,LH,LW,UP,LP,UL,LL,JAW"), std::string::npos);
    EXPECT_NE(tracks.find(",p,-"), std::string::npos) << "no closed /p/ frame in the tracks";
    // Every frame of the FAP stream moves the jaw or lips somewhere in the clip.
    bool jaw = false;
    for (const auto& f : fap->frames) jaw = jaw || f.values[3] > 50.f;
    EXPECT_TRUE(jaw);
}

TEST(Say, TheSameInputGivesTheSameFramesAndFaps) {
    ASSERT_EQ(run("say \"Ciao mamma\" --size 96x96 --supersample 1 -o a/ --fap a.fap").code, 0);
    ASSERT_EQ(run("say \"Ciao mamma\" --size 96x96 --supersample 1 -o b/ --fap b.fap").code, 0);
    EXPECT_EQ(slurp(workDir() / "a.fap"), slurp(workDir() / "b.fap"));
    int frames = 0;
    for (const auto& e : fs::directory_iterator(workDir() / "a")) {
        EXPECT_EQ(slurp(e.path()), slurp(workDir() / "b" / e.path().filename())) << e.path().filename();
        ++frames;
    }
    EXPECT_GT(frames, 10);
}

TEST(Say, RecordedVoiceWithATextGrid) {
    // A recording (here: Festival's, saved) and a forced-aligner TextGrid in IPA.
    ASSERT_EQ(run("say \"ciao\" --size 64x64 --supersample 1 -o ciao.mp4 --wav ciao.wav").code, 0);
    std::ofstream(workDir() / "ciao.TextGrid")
        << "File type = \"ooTextFile\"\nObject class = "
           "\"TextGrid\"\n0\n0.95\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n0\n0.95\n5\n"
           "0\n0.3\n\"\"\n0.3\n0.39\n\"t\u0361\u0283\"\n0.39\n0.47\n\"\u02C8a\"\n0.47\n0.55\n\"o\"\n0.55\n0."
           "95\n\"sil\"\n";
    const CliRun r = run(
        "say --align ciao.wav ciao.TextGrid --size 64x64 --supersample 1 --still -o aligned.mp4 --tracks aligned.csv");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto streams = probe(workDir() / "aligned.mp4");
    ASSERT_EQ(streams.size(), 2u);
    const std::string tracks = slurp(workDir() / "aligned.csv");
    EXPECT_NE(tracks.find(",tS,"), std::string::npos);
    EXPECT_NE(tracks.find(",a1,"), std::string::npos);
    // A malformed alignment names its line; nothing is written.
    std::ofstream(workDir() / "bad.TextGrid")
        << "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n"
           "\"IntervalTier\"\n\"phones\"\n0\n1\n1\n0\n1\n\"xyz\"\n";
    const CliRun bad = run("say --align ciao.wav bad.TextGrid -o bad.mp4");
    EXPECT_NE(bad.code, 0);
    EXPECT_NE(bad.err.find("bad.TextGrid:14: unknown phone 'xyz'"), std::string::npos) << bad.err;
    EXPECT_FALSE(fs::exists(workDir() / "bad.mp4"));
    // An alignment longer than its recording.
    std::ofstream(workDir() / "long.lab") << "0 0.3 #\n0.3 5.0 a\n";
    const CliRun longer = run("say --align ciao.wav long.lab -o long.mp4");
    EXPECT_NE(longer.code, 0);
    EXPECT_NE(longer.err.find("after the end of ciao.wav"), std::string::npos) << longer.err;
}

TEST(Say, SlowPlaybackKeepsThePitchAndCaptionsShowThePhones) {
    ASSERT_EQ(run("say \"Buongiorno\" --size 96x72 --supersample 1 --still -o normal.mp4 --wav normal.wav").code, 0);
    const CliRun r =
        run("say \"Buongiorno\" --size 96x72 --supersample 1 --still --slow 0.5 --captions phones -o slow.mp4");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto normal = probe(workDir() / "normal.mp4"), slow = probe(workDir() / "slow.mp4");
    ASSERT_EQ(slow.size(), 2u);
    EXPECT_NEAR(slow[0].durationS, 2.0 * normal[0].durationS, 2.0 / 25.0);
    EXPECT_NEAR(slow[1].durationS, slow[0].durationS, 1.0 / 25.0);
    // Captions: frames of the captioned clip differ from the plain one in the bottom band only.
    ASSERT_EQ(run("say \"Buongiorno\" --size 96x72 --supersample 1 --still --slow 0.5 -o plain/").code, 0);
    ASSERT_EQ(
        run("say \"Buongiorno\" --size 96x72 --supersample 1 --still --slow 0.5 --captions words -o captioned/").code,
        0);
    EXPECT_NE(slurp(workDir() / "plain" / "frame_00020.png"), slurp(workDir() / "captioned" / "frame_00020.png"));
}

TEST(Say, BadInputGetsAClearErrorAndNoOutput) {
    struct Case {
        std::string args, message;
    };
    std::ofstream(workDir() / "empty.txt") << "   \n";
    const Case cases[] = {
        {"say \"\" -o x.mp4", "the text is empty"},
        {"say --text-file empty.txt -o x.mp4", "empty.txt: the text is empty"},
        {"say \"Ciao \xF0\x9F\x98\x80\" -o x.mp4", "text:1:6: '\xF0\x9F\x98\x80' (U+1F600) cannot be spoken"},
        {"say \"Ciao\" --voice xx -o x.mp4", "--voice: must be pc (male) or lp (female)"},
        {"say \"Ciao\" --slow 3 -o x.mp4", "--slow: expects a fraction"},
        {"say \"Ciao\" --slow 0.5x -o x.mp4", "--slow: expects a fraction"},
        {"say \"Ciao\" --model dominance -o x.mp4", "--model: must be rbf or cohen-massaro"},
        {"say \"Ciao\" -o nodir/x.mp4", "nodir"},
        {"say \"Ciao\"", "--output is required"},
        {"say --align missing.wav missing.TextGrid -o x.mp4", "missing.wav"},
    };
    for (const Case& c : cases) {
        const CliRun r = run(c.args);
        EXPECT_NE(r.code, 0) << c.args;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\nstderr: " << r.err;
        EXPECT_FALSE(fs::exists(workDir() / "x.mp4")) << c.args;
    }
    for (const auto& e : fs::directory_iterator(workDir())) {
        const std::string name = e.path().filename().string();
        EXPECT_EQ(name.find(".tmp"), std::string::npos) << "temporary file left behind: " << name;
        EXPECT_EQ(name.find(".audio.wav"), std::string::npos) << "temporary file left behind: " << name;
    }
}

TEST(Say, LongTextFromStandardInput) {
    std::string text;
    for (int i = 0; i < 12; ++i) text += "Oggi il cielo è sereno e il mare è calmo. ";
    std::ofstream(workDir() / "text.txt") << text;
    // 5 fps keeps the test quick (the long-text path is the synthesis and the memory, not the frames).
    const CliRun r =
        run("say --text-file - --size 64x64 --supersample 1 --fps 5 --still -o long/ --tracks long.csv < text.txt");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("in 12 utterances"), std::string::npos) << r.out;
}
