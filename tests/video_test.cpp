// Animations: evaluation is a pure function of time; `labbra render` writes identical PNG
// frames run after run, and an MP4 that ffprobe reads as H.264 yuv420p at the requested fps with
// the right frame count and an audio stream when a WAV is given.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "labbra/media/scene.h"
#include "labbra/media/video.h"
#include "labbra/mpeg4/animation.h"

namespace fs = std::filesystem;

namespace {

fs::path outDir(const std::string& name) {
    fs::path d = fs::path(LABBRA_BINARY_DIR) / "test-output" / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void writeWav(const fs::path& path, double seconds) {
    const int rate = 16000;
    const int n = static_cast<int>(seconds * rate);
    std::ofstream out(path, std::ios::binary);
    auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    auto u16 = [&](uint16_t v) { out.write(reinterpret_cast<const char*>(&v), 2); };
    out.write("RIFF", 4);
    u32(36 + n * 2);
    out.write("WAVEfmt ", 8);
    u32(16);
    u16(1);
    u16(1);
    u32(rate);
    u32(rate * 2);
    u16(2);
    u16(16);
    out.write("data", 4);
    u32(n * 2);
    for (int i = 0; i < n; ++i) u16(static_cast<uint16_t>(int16_t(8000 * std::sin(2 * 3.14159265 * 220 * i / rate))));
}

std::string probe(const fs::path& file, const std::string& entries, const std::string& stream) {
    const fs::path out = file.string() + ".probe";
    const std::string cmd = "ffprobe -v error -select_streams " + stream +
                            " -count_frames -show_entries stream=" + entries + " -of default=nw=1 '" + file.string() +
                            "' > '" + out.string() + "'";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
    return slurp(out);
}

}  // namespace

TEST(Animation, EvaluationIsAPureFunctionOfTime) {
    const labbra::FapAnimation a = labbra::demoAnimation(3.0, 25.0);
    EXPECT_EQ(a.frameCount(), 75);
    // The same time gives the same frame, whatever was evaluated before.
    const labbra::FapFrame x = a.evaluate(1.234);
    (void)a.evaluate(2.9);
    (void)a.evaluate(0.1);
    const labbra::FapFrame y = a.evaluate(1.234);
    EXPECT_EQ(x.values, y.values);
    // Keys are hit exactly; linear tracks interpolate linearly.
    labbra::FapTrack t;
    t.fapNumber = 3;
    t.interpolation = labbra::Interpolation::Linear;
    t.keys = {{0.0, 0.f}, {1.0, 100.f}, {2.0, 0.f}};
    EXPECT_FLOAT_EQ(t.evaluate(0.25), 25.f);
    EXPECT_FLOAT_EQ(t.evaluate(1.0), 100.f);
    EXPECT_FLOAT_EQ(t.evaluate(-1.0), 0.f);
    EXPECT_FLOAT_EQ(t.evaluate(9.0), 0.f);
    t.interpolation = labbra::Interpolation::Smooth;
    EXPECT_FLOAT_EQ(t.evaluate(1.0), 100.f);
    EXPECT_GT(t.evaluate(0.5), 0.f);
    EXPECT_LT(t.evaluate(0.5), 100.f);
}

TEST(Animation, ParserReportsFields) {
    auto ok = labbra::parseAnimation(
        R"({"format":"labbra-animation","version":1,"fps":30,"duration_s":2,"tracks":{"open_jaw":{"keys":[[0,0],[1,500]]},"4":{"interpolation":"linear","keys":[[0,-20]]}}})",
        "a.json");
    ASSERT_TRUE(ok.ok()) << ok.error().message;
    EXPECT_EQ(ok->tracks.size(), 2u);
    EXPECT_EQ(ok->frameCount(), 60);
    auto err = [](const std::string& text) {
        auto r = labbra::parseAnimation(text, "a.json");
        EXPECT_FALSE(r.ok());
        return r.ok() ? std::string() : r.error().message;
    };
    const std::string head = R"({"format":"labbra-animation","version":1,"fps":25,"duration_s":1,"tracks":)";
    EXPECT_NE(err(head + R"({"open_jaws":{"keys":[[0,1]]}}})").find("tracks.open_jaws: unknown FAP"),
              std::string::npos);
    EXPECT_NE(err(head + R"({"open_jaw":{"keys":[[0,1],[0,2]]}}})").find("keys[1][0]: key times must increase"),
              std::string::npos);
    EXPECT_NE(err(head + R"({"open_jaw":{"keys":[[0,-1]]}}})").find("unidirectional"), std::string::npos);
    EXPECT_NE(err(head + R"({"open_jaw":{"keys":[[0,"x"]]}}})").find("keys[0][1]: expected a number"),
              std::string::npos);
    EXPECT_NE(err(R"({"format":"labbra-animation","version":1,"fps":0,"duration_s":1,"tracks":{}})").find("fps"),
              std::string::npos);
    EXPECT_NE(err("{\n\"format\": \n}").find("a.json:3"), std::string::npos);
}

TEST(Animation, DefaultSceneParses) {
    auto scene = labbra::parseScene(labbra::defaultSceneJson(), "scenes/default.json");
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    EXPECT_EQ(scene->render.width, 512);
    auto bad =
        labbra::parseScene(R"({"format":"labbra-scene","version":1,"lights":{"key":{"direction":[0,0,0]}}})", "s.json");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("light directions"), std::string::npos);
}

TEST(Video, PngFramesAreIdenticalRunAfterRun) {
    labbra::AnimationRenderOptions o;
    o.animation = labbra::demoAnimation(0.4, 25.0);
    o.render.width = o.render.height = 96;
    o.validation = true;
    const fs::path a = outDir("frames_a"), b = outDir("frames_b");
    o.output = a.string();
    auto ra = labbra::renderAnimation(o);
    ASSERT_TRUE(ra.ok()) << ra.error().message;
    o.output = b.string();
    auto rb = labbra::renderAnimation(o);
    ASSERT_TRUE(rb.ok()) << rb.error().message;
    EXPECT_EQ(ra->frames, 10);
    for (int f = 0; f < 10; ++f) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%05d.png", f);
        const std::string x = slurp(a / name), y = slurp(b / name);
        ASSERT_GT(x.size(), 100u) << name;
        EXPECT_EQ(x, y) << name;
    }
}

TEST(Video, Mp4IsH264AtTheRequestedFpsWithAudio) {
    const fs::path dir = outDir("mp4");
    writeWav(dir / "tone.wav", 2.0);
    labbra::AnimationRenderOptions o;
    o.animation = labbra::demoAnimation(2.0, 30.0);
    o.render.width = o.render.height = 96;
    o.layout = labbra::Layout::SideBySide;
    o.output = (dir / "clip.mp4").string();
    o.audioPath = (dir / "tone.wav").string();
    auto r = labbra::renderAnimation(o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const std::string v = probe(o.output, "codec_name,pix_fmt,r_frame_rate,nb_read_frames,width", "v:0");
    EXPECT_NE(v.find("codec_name=h264"), std::string::npos) << v;
    EXPECT_NE(v.find("pix_fmt=yuv420p"), std::string::npos) << v;
    EXPECT_NE(v.find("r_frame_rate=30/1"), std::string::npos) << v;
    EXPECT_NE(v.find("nb_read_frames=60"), std::string::npos) << v;
    EXPECT_NE(v.find("width=192"), std::string::npos) << v;  // front and profile side by side
    const std::string aud = probe(o.output, "codec_type", "a:0");
    EXPECT_NE(aud.find("codec_type=audio"), std::string::npos) << aud;
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos);
}

TEST(Video, BadOutputsFailCleanly) {
    labbra::AnimationRenderOptions o;
    o.animation = labbra::demoAnimation(0.2, 25.0);
    o.render.width = o.render.height = 64;
    o.output = "/nonexistent/dir/x.mp4";
    auto r = labbra::renderAnimation(o);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("does not exist"), std::string::npos);
    const fs::path dir = outDir("bad");
    o.output = (dir / "x.mp4").string();
    o.audioPath = (dir / "missing.wav").string();
    r = labbra::renderAnimation(o);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("no such audio file"), std::string::npos);
    o.audioPath.clear();
    o.ffmpegPath = "/no/ffmpeg";
    r = labbra::renderAnimation(o);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("apt-get install ffmpeg"), std::string::npos);
    EXPECT_FALSE(fs::exists(dir / "x.mp4"));
}
