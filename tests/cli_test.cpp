// The command-line tool as a user runs it: outputs, bad input, exit codes, no partial files.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_support.h"

namespace fs = std::filesystem;

namespace {

#if LABBRA_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

using labbra::test::CliRun;
using labbra::test::slurp;

fs::path workDir() {
    static const fs::path dir = labbra::test::testDir("cli");
    return dir;
}

CliRun run(const std::string& args, const std::string& env = "") { return labbra::test::runCli(workDir(), args, env); }

void expectFailure(const std::string& args, const std::string& message) {
    fs::remove(workDir() / "bad.png");
    const CliRun r = run(args + " -o bad.png");
    EXPECT_NE(r.code, 0) << args;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\nstderr: " << r.err;
    EXPECT_FALSE(fs::exists(workDir() / "bad.png")) << "a failed command left " << args;
    for (const auto& e : fs::directory_iterator(workDir()))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << "temporary file left behind";
}

}  // namespace

TEST(Cli, PoseWritesAPng) {
    fs::remove(workDir() / "a.png");
    const CliRun r = run("pose --fap open_jaw=600 --size 128x128 --validate -o a.png");
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string png = slurp(workDir() / "a.png");
    ASSERT_GT(png.size(), 1000u);
    EXPECT_EQ(png.substr(1, 3), "PNG");
    EXPECT_NE(r.out.find("wrote a.png"), std::string::npos);
}

TEST(Cli, PoseRejectsBadInput) {
    expectFailure("pose --fap nope=3", "unknown FAP 'nope'");
    expectFailure("pose --fap open_jaw=abc", "'abc' is not a number");
    expectFailure("pose --fap open_jaw=nan", "must be finite");
    expectFailure("pose --fap open_jaw=-10", "unidirectional");
    expectFailure("pose --fap raise_b_midlip=1e12", "out of range");
    expectFailure("pose --fap", "--output is required");      // "-o" is taken as --fap's value
    expectFailure("pose --supersample 2x", "--supersample");  // a number is the whole argument
    expectFailure("pose --view top", "--view must be");
    expectFailure("pose --size 12", "--size expects");
    expectFailure("pose --size 4x4", "size must be between");
    expectFailure("pose --samples 3", "samples must be");
    expectFailure("pose --frobnicate", "unknown argument '--frobnicate'");
    {
        std::ofstream(workDir() / "broken.json")
            << "{\n  \"format\": \"labbra-zones\",\n  \"version\": 1,\n  \"faps\": {\n    \"open_jaw\": \n}\n";
        expectFailure("pose --zones broken.json", "broken.json:6");
    }
    {
        std::ofstream(workDir() / "inconsistent.json")
            << R"({"format":"labbra-zones","version":1,"faps":{"open_jaw":{"zones":[{"centre":"2.1","radii_mm":[5,5,5],"regions":{"elbow":1}}]}}})";
        expectFailure("pose --zones inconsistent.json", "faps.open_jaw.zones[0].regions.elbow");
    }
    expectFailure("pose --zones missing.json", "missing.json: cannot open");
    // No output directory: refused before rendering, nothing written.
    const CliRun r = run("pose -o no/such/dir/x.png");
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
}

TEST(Cli, PoseOfAnotherSpeaker) {
    // --identity reaches the face: another speaker, the same one again, and refusals by name.
    ASSERT_EQ(run("pose --size 96x96 -o mean.png").code, 0);
    ASSERT_EQ(run("pose --size 96x96 --identity 4 -o four.png").code, 0);
    ASSERT_EQ(run("pose --size 96x96 --identity 4 -o again.png").code, 0);
    EXPECT_NE(slurp(workDir() / "mean.png"), slurp(workDir() / "four.png"));
    EXPECT_EQ(slurp(workDir() / "four.png"), slurp(workDir() / "again.png"));
    std::ofstream(workDir() / "speaker.json") << R"({"identity_coefficients": [1.5, -0.5, 9]})";
    expectFailure("pose --identity-coeffs speaker.json", "speaker.json: identity_coefficients[2]");
    expectFailure("pose --identity 3 --identity-coeffs speaker.json", "excludes");
    expectFailure("pose --identity 3 --face head.glb head.face.json", "head.glb: an identity");
    expectFailure("pose --identity-coeffs nowhere.json", "nowhere.json");
}

TEST(Cli, PoseShowsAnExpressionThroughTheHeadsOwnShapes) {
    // FAP 2's joy on the scanned head is its own smile: the same picture as the shapes by hand,
    // and not the neutral face; validation on (the rig gains the morph targets).
    ASSERT_EQ(run("pose --size 96x96 -o plain.png").code, 0);
    const CliRun joy = run("pose --size 96x96 --expression joy --validate -o joy.png");
    ASSERT_EQ(joy.code, 0) << joy.err;
    const CliRun byHand =
        run("pose --size 96x96 --shape mouthSmile_L=1 --shape mouthSmile_R=1 --shape cheekSquint_L=0.6 "
            "--shape cheekSquint_R=0.6 --shape eyeSquint_L=0.4 --shape eyeSquint_R=0.4 --shape mouthUpperUp_L=0.5 "
            "--shape mouthUpperUp_R=0.5 --shape mouthLowerDown_L=0.3 --shape mouthLowerDown_R=0.3 --shape jawOpen=0.1 "
            "-o byhand.png");
    ASSERT_EQ(byHand.code, 0) << byHand.err;
    EXPECT_NE(slurp(workDir() / "plain.png"), slurp(workDir() / "joy.png"));
    EXPECT_EQ(slurp(workDir() / "joy.png"), slurp(workDir() / "byhand.png"));
    expectFailure("pose --expression happy", "--expression happy: not one of the face's expressions (joy,");
    expectFailure("pose --expression joy=64", "whole number in 0..63");
    expectFailure("pose --shape mouthSmile_L=2", "weight in [0, 1]");
    expectFailure("pose --shape grin=1", "--shape grin: ict_head has no such shape");
}

TEST(Cli, EvaluateExpressionsRefusesByName) {
    expectFailure("evaluate expressions --shapes mouthClose", "jawOpen+mouthClose");
    expectFailure("evaluate expressions --shapes jawOpen,mouthSmirk", "'mouthSmirk'");
    expectFailure("evaluate expressions --face head.glb head.face.json", "a glTF head has none");
    expectFailure("evaluate expressions --shapes jawOpen --lip-region nowhere.json", "nowhere.json");
    expectFailure("evaluate expressions --face-weight 2", "--face-weight");
}

TEST(Cli, FapsJsonListsAll68) {
    const CliRun r = run("faps --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_TRUE(j.is_array());
    ASSERT_EQ(j.size(), 68u);
    for (const auto& row : j) {
        for (const char* key : {"number", "name", "unit", "bidirectional", "feature_point", "implemented"})
            EXPECT_TRUE(row.contains(key)) << key;
        const int n = row["number"].get<int>();
        EXPECT_EQ(row["implemented"].get<bool>(), n >= 3) << n;
    }
    EXPECT_EQ(j[2]["name"], "open_jaw");
    EXPECT_EQ(j[2]["unit"], "MNS");
    EXPECT_EQ(j[2]["feature_point"], "2.1");
    EXPECT_EQ(j[2]["bidirectional"], false);
    const CliRun text = run("faps");
    EXPECT_EQ(text.code, 0);
    EXPECT_NE(text.out.find("stretch_l_cornerlip"), std::string::npos);
}

TEST(Cli, NoVulkanDriverGivesAnInstallHint) {
    const CliRun r =
        run("pose -o nogpu.png", "VK_DRIVER_FILES=/nonexistent/icd.json VK_ICD_FILENAMES=/nonexistent/icd.json ");
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("mesa-vulkan-drivers"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(workDir() / "nogpu.png"));
}

TEST(Cli, UnknownCommandFails) {
    const CliRun r = run("fly");
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("unknown command 'fly'"), std::string::npos);
}

namespace {
void touch(const fs::path& p) { std::ofstream(p) << "stale"; }
}  // namespace

// kill -9 during `render` leaves the encoder's hidden temporary behind; the next run into the same
// folder removes the temporaries of its own outputs, and nothing else.
TEST(Cli, AnInterruptedRunsTemporariesAreRemovedByTheNextRun) {
    const fs::path dir = labbra::test::testDir("cli-interrupted", true);
    // A run killed while it encodes: wait for its temporary video, then SIGKILL it.
    const std::string killed = "cd '" + dir.string() + "' && ('" + LABBRA_CLI +
                               "' render --demo 20 --size 64x64 -o clip.mp4 >/dev/null 2>&1 & pid=$!; "
                               "for i in $(seq 1 300); do [ -s .clip.mp4.tmp.mp4 ] && break; sleep 0.05; done; "
                               "kill -9 $pid; wait $pid 2>/dev/null; true)";
    ASSERT_EQ(std::system(killed.c_str()), 0);
    ASSERT_TRUE(fs::exists(dir / ".clip.mp4.tmp.mp4")) << "the killed run left no temporary to clean";
    EXPECT_FALSE(fs::exists(dir / "clip.mp4"));
    // What other interrupted runs leave: an atomic write's temporary, say's audio and its own write.
    for (const char* ours : {".clip.mp4.tmp-Ab12Cd", ".clip.mp4.tmp.wav", "..clip.mp4.tmp.wav.tmp-x9Y8z7"})
        touch(dir / ours);
    // Not ours: another output's temporaries, the user's own hidden files, near misses.
    const char* others[] = {".other.mp4.tmp.mp4",     ".other.mp4.tmp-Ab12Cd", ".clip.mp4.notes",
                            ".clip.mp4.tmp-toolong1", ".clip.mp4.tmp-ab!cde",  "clip.mp4.tmp.mp4",
                            ".clip.mp4.tmp."};
    for (const char* other : others) touch(dir / other);
    const CliRun r = labbra::test::runCli(dir, "render --demo 0.2 --size 64x64 -o clip.mp4");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir / "clip.mp4"));
    for (const char* ours :
         {".clip.mp4.tmp.mp4", ".clip.mp4.tmp-Ab12Cd", ".clip.mp4.tmp.wav", "..clip.mp4.tmp.wav.tmp-x9Y8z7"})
        EXPECT_FALSE(fs::exists(dir / ours)) << ours << " was left";
    for (const char* other : others) EXPECT_TRUE(fs::exists(dir / other)) << other << " was removed";
    // A PNG sequence: a frame's temporary goes, a file that is no frame's stays.
    fs::create_directories(dir / "frames");
    touch(dir / "frames" / ".frame_00003.png.tmp-Qw3rTy");
    touch(dir / "frames" / ".notes.png.tmp-Qw3rTy");
    const CliRun f = labbra::test::runCli(dir, "render --demo 0.12 --size 64x64 -o frames/");
    ASSERT_EQ(f.code, 0) << f.err;
    EXPECT_TRUE(fs::exists(dir / "frames" / "frame_00002.png"));
    EXPECT_FALSE(fs::exists(dir / "frames" / ".frame_00003.png.tmp-Qw3rTy"));
    EXPECT_TRUE(fs::exists(dir / "frames" / ".notes.png.tmp-Qw3rTy"));
}

// Every subcommand explains itself: `--help` and `-h` exit 0 with its usage and options.
TEST(Cli, EverySubcommandAnswersHelp) {
    const CliRun top = run("--help");
    ASSERT_EQ(top.code, 0) << top.err;
    for (const char* command : {"say", "render", "pose", "export", "faps", "fit", "batch", "evaluate",
                                "evaluate lipreading", "evaluate expressions", "check", "check gpu", "generate-head"}) {
        EXPECT_NE(top.out.find(std::string(command).substr(0, std::string(command).find(' '))), std::string::npos);
        for (const char* flag : {"--help", "-h"}) {
            const CliRun r = run(std::string(command) + " " + flag);
            EXPECT_EQ(r.code, 0) << command << " " << flag << "\n" << r.err;
            EXPECT_NE(r.out.find("Usage: labbra " + std::string(command)), std::string::npos) << r.out;
            EXPECT_NE(r.out.find("Options:"), std::string::npos) << r.out;
        }
    }
    EXPECT_EQ(run("help").code, 0);
    const CliRun none = run("");
    EXPECT_NE(none.code, 0);
    EXPECT_NE(none.err.find("Subcommands:"), std::string::npos) << none.err;
    const CliRun what = run("evaluate lipreeding");
    EXPECT_NE(what.code, 0);
    EXPECT_NE(what.err.find("expected one of: lipreading"), std::string::npos) << what.err;
}

// Every command of the README's "Using the tool" runs as written, from a folder that holds the
// files a user would bring (made here: a text, an animation, a recording with its TextGrid, a
// .fap stream, a glTF head, a manifest). Paths outside the folder (/shared) are redirected into
// it. The full lip-reading and alignment evaluations and the fits take minutes and run in
// benchmarks/ (their reduced forms are in lipreading_test, aligner_test and the fitting
// consumer); under the sanitizers only the
// quick commands run.
TEST(Cli, TheReadmeCommandsRunAsWritten) {
    const fs::path dir = labbra::test::testDir("cli-readme", true);
    const std::string readme = slurp(fs::path(LABBRA_SOURCE_DIR) / "README.md");
    const size_t from = readme.find("## Using the tool"), to = readme.find("## The engine as a library");
    ASSERT_NE(from, std::string::npos);
    ASSERT_NE(to, std::string::npos);
    std::vector<std::string> commands;
    std::istringstream lines(readme.substr(from, to - from));
    for (std::string line; std::getline(lines, line);) {
        if (!line.starts_with("build/labbra ")) continue;
        const size_t comment = line.find("  #");
        if (comment != std::string::npos) line = line.substr(0, comment);
        while (!line.empty() && line.back() == ' ') line.pop_back();
        commands.push_back(line.substr(std::string("build/labbra ").size()));
    }
    ASSERT_GE(commands.size(), 25u);
    // What a user brings.
    fs::create_directories(dir / "out");
    fs::create_directories(dir / "scenes");
    fs::create_directories(dir / "engine/data/default_head");
    fs::copy_file(fs::path(LABBRA_SOURCE_DIR) / "scenes/lipreading.json", dir / "scenes/lipreading.json");
    std::ofstream(dir / "story.txt") << "C'era una volta un re. Aveva una figlia.\n";
    std::ofstream(dir / "anim.json") << R"({"format": "labbra-animation", "version": 1, "fps": 25, "duration_s": 0.4,
        "tracks": {"open_jaw": {"keys": [[0, 0], [0.2, 500], [0.4, 0]]}}})";
    std::ofstream(dir / "corpus.jsonl") << "{\"id\": \"u1\", \"text\": \"Ciao\", \"size\": \"64x64\"}\n";
    const auto prepare = [&](const std::string& args) {
        const CliRun r = labbra::test::runCli(dir, args);
        ASSERT_EQ(r.code, 0) << args << "\n" << r.err;
    };
    const bool quickOnly = kSanitized;
    if (!quickOnly) {
        // The recording the README's --align, --audio and align commands take, with its text.
        prepare(
            "say \"Buongiorno a tutti.\" --size 64x64 -o prep/ --wav voice.wav --textgrid voice.TextGrid --fap "
            "greta.fap");
        std::ofstream(dir / "voice.txt") << "Buongiorno a tutti.\n";
        prepare("export --gltf my_head.glb --face-description my_head.face.json");
    }
    // The human test takes minutes at its defaults and human-results needs people's answers:
    // human_test_test runs both on a small test with scripted listeners.
    const std::vector<std::string> slow = {"evaluate lipreading", "evaluate alignment", "evaluate human-", "fit"};
    int ran = 0;
    for (std::string command : commands) {
        const bool quick = command.starts_with("pose") || command.starts_with("faps") ||
                           command.starts_with("generate-head") || command.starts_with("batch --slurm-script");
        if (quickOnly && (!quick || command.find("--face") != std::string::npos)) continue;
        if (std::any_of(slow.begin(), slow.end(), [&](const std::string& s) { return command.starts_with(s); }))
            continue;
        for (size_t at; (at = command.find("/shared/")) != std::string::npos;) command.replace(at, 8, "out/shared-");
        const CliRun r = labbra::test::runCli(dir, command);
        EXPECT_EQ(r.code, 0) << command << "\n" << r.err;
        ++ran;
    }
    EXPECT_GE(ran, quickOnly ? 7 : 20);  // quick: three poses, two listings, the head, the Slurm script
    if (quickOnly) return;
    for (const char* output : {"out/ciao.mp4", "out/story.mp4", "out/slow.mp4", "out/ciao.fap", "out/voice.mp4",
                               "b.png", "mouth.png", "out/demo.mp4", "out/clip.mp4", "out/frames/frame_00009.png",
                               "out/ciao.glb", "out/web/index.html", "out/corpus/index.jsonl"})
        EXPECT_TRUE(fs::exists(dir / output)) << output;
}
