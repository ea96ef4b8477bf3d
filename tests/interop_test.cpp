// Interoperability: .fap streams from other players in their real-world variants, the
// high-level FAPs (visemes and expressions) of the default head, and .fap playback.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <algorithm>
#include <random>
#include <sstream>

#include "labbra/bridge/articulation_faps.h"
#include "labbra/bridge/blendshape_drive.h"
#include "labbra/bridge/high_level_faps.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/gpu/face_renderer.h"
#include "labbra/mpeg4/fap_stream.h"
#include "labbra/mpeg4/high_level.h"
#include "labbra/speech/articulation.h"
#include "test_support.h"

namespace fs = std::filesystem;

using labbra::Vec3;
namespace {

using Setup = labbra::test::DefaultHead;
const Setup& setup() { return labbra::test::defaultHead(); }
const labbra::HighLevelFaps& highLevel() {
    static const labbra::HighLevelFaps h = [] {
        auto r = labbra::defaultHighLevelFaps(setup().face, setup().rig);
        if (!r) {
            ADD_FAILURE() << r.error().message;
            std::abort();
        }
        return r.value();
    }();
    return h;
}

std::string mask(std::initializer_list<int> on, int tokens = 68) {
    std::string m;
    for (int n = 1; n <= tokens; ++n) {
        bool set = false;
        for (int k : on) set = set || k == n;
        m += (n > 1 ? " " : "") + std::string(set ? "1" : "0");
    }
    return m;
}

labbra::ArticulatoryState articulationOf(const labbra::FapFrame& f) {
    std::vector<Vec3> positions, normals;
    labbra::deform(setup().rig, f, positions, normals);
    return labbra::measureArticulation(setup().face, positions);
}

}  // namespace

TEST(FapStream, ReadsTheQuirksOfRealWriters) {
    // Greta: 69 mask tokens, trailing spaces, frame numbers relative to the first (here from 250).
    const std::string greta = "2.1 AU_Interpolation 25 2\n" + mask({19, 20, 21, 22}, 69) + " \n250 512 512 0 0 \n" +
                              mask({19, 20, 21, 22}, 69) + " \n251 1024 1024 0 0 \n";
    auto g = labbra::parseFapStream(greta, "greta.fap");
    ASSERT_TRUE(g) << g.error().message;
    auto ga = labbra::fapStreamAnimation(*g, highLevel());
    ASSERT_TRUE(ga) << ga.error().message;
    EXPECT_FLOAT_EQ(ga->evaluate(0.0)[19], 512.f);
    EXPECT_FLOAT_EQ(ga->evaluate(0.04)[19], 1024.f);
    EXPECT_FLOAT_EQ(ga->evaluate(0.02)[19], 768.f);  // linear between frames
    EXPECT_EQ(ga->frameCount(), 2);
    // Xface: CRLF, comments between frames, floats, a mask that changes (a FAP left out holds).
    const std::string xface = "# Xface\r\n2.1 C:\\faps\\joy.fap 25 3\r\n" + mask({3, 48}) +
                              "\r\n0 100.5 2000\r\n# comment\r\n" + mask({48}) + "\r\n1 2500\r\n" + mask({3}) +
                              "\r\n2 300\r\n";
    auto x = labbra::parseFapStream(xface, "joy.fap");
    ASSERT_TRUE(x) << x.error().message;
    auto xa = labbra::fapStreamAnimation(*x, highLevel());
    ASSERT_TRUE(xa) << xa.error().message;
    EXPECT_FLOAT_EQ(xa->evaluate(0.04)[3], 100.5f);  // held through the frame without it
    EXPECT_FLOAT_EQ(xa->evaluate(0.08)[48], 2500.f);
    EXPECT_FLOAT_EQ(xa->evaluate(0.08)[3], 300.f);
    // A name with spaces (a file name, as real tools write it): everything between the version and
    // the last two numbers; the frame count and rate still come from the last two.
    const std::string spaced = "2.1 AU Interpolation_1270.fap 25 1\n" + mask({3}) + "\n0 420\n";
    auto sp = labbra::parseFapStream(spaced, "spaced.fap");
    ASSERT_TRUE(sp) << sp.error().message;
    EXPECT_EQ(sp->name, "AU Interpolation_1270.fap");
    EXPECT_DOUBLE_EQ(sp->fps, 25.0);
    ASSERT_EQ(sp->frames.size(), 1u);
    EXPECT_FLOAT_EQ(sp->frames[0].values[3], 420.f);
    auto tabbed = labbra::parseFapStream("2.1 my \t take  2 30 1\n" + mask({3}) + "\n0 1\n", "tabbed.fap");
    ASSERT_TRUE(tabbed) << tabbed.error().message;
    EXPECT_EQ(tabbed->name, "my \t take  2");
    EXPECT_DOUBLE_EQ(tabbed->fps, 30.0);
    // Real errors, with the line.
    struct Case {
        std::string text, expected;
    };
    const Case cases[] = {
        {"2.1 x 25 1\n" + mask({3}) + "\n0 1 2\n", "bad.fap:3: expected 2 values"},
        {"2.1 x 25 2\n" + mask({3}) + "\n5 1\n" + mask({3}) + "\n5 2\n", "bad.fap:5: frame number 5 does not follow 5"},
        {"2.1 x -3 1\n" + mask({3}) + "\n0 1\n", "bad.fap:1: fps must be a number in (0, 1000]"},
        {"2.1 x 25 1e12\n", "bad.fap:1: nframes must be a whole number"},
        {"2.1 25 1\n", "bad.fap:1: expected the header 'version name fps nframes'"},
        {"2.1 a name 25 one\n", "bad.fap:1: nframes must be a whole number"},
        {"2.1 x 25 1\n" + mask({1}) + "\n0 1 2 x 0\n", "bad.fap:3: viseme (FAP 1) value 'x' must be an integer"},
        {"2.1 x 25 1\n1 0 2" + mask({}).substr(5) + "\n0 1\n", "bad.fap:2: mask flag 3 must be 0 or 1"},
    };
    for (const Case& c : cases) {
        auto r = labbra::parseFapStream(c.text, "bad.fap");
        ASSERT_FALSE(r) << c.text;
        EXPECT_NE(r.error().message.find(c.expected), std::string::npos)
            << r.error().message << "\n  expected: " << c.expected;
    }
}

TEST(HighLevel, VisemesFollowTheItalianLipModelAndBlendAsTheStandardSays) {
    const auto& h = highLevel();
    EXPECT_EQ(h.visemeNames[1], "PP");
    EXPECT_EQ(h.visemeNames[14], "ou");
    EXPECT_EQ(h.expressionNames[1], "joy");
    EXPECT_EQ(h.expressionNames[6], "surprise");
    // PP closes the lips (compression), aa opens them, ou rounds and protrudes them, FF tucks the
    // lower lip back.
    const auto pp = articulationOf(h.visemes[1]), aa = articulationOf(h.visemes[10]),
               ou = articulationOf(h.visemes[14]), ff = articulationOf(h.visemes[2]);
    EXPECT_LT(pp[labbra::Articulator::LH], 0.f);
    EXPECT_GT(aa[labbra::Articulator::LH], 15.f);
    EXPECT_LT(ou[labbra::Articulator::LW], -2.f);
    EXPECT_GT(ou[labbra::Articulator::UP], 1.f);
    EXPECT_LT(ff[labbra::Articulator::LP], -2.f);
    // viseme1 x blend/63 + viseme2 x (1 - blend/63).
    labbra::FapStreamFrame f;
    f.mask.set(0);
    f.viseme = {1, 10, 21, 0};
    const labbra::FapFrame mix = h.resolve(f);
    for (int n = 3; n <= 68; ++n)
        EXPECT_NEAR(mix[n], h.visemes[1][n] * 21.0 / 63.0 + h.visemes[10][n] * 42.0 / 63.0, 1e-3) << n;
    // Expressions add with their intensities; the frame's own low-level FAPs add on top.
    labbra::FapStreamFrame e;
    e.mask.set(1);
    e.mask.set(18);  // FAP 19
    e.expression = {1, 63, 6, 32, 0, 0};
    e.values[19] = 200.f;
    const labbra::FapFrame both = h.resolve(e);
    EXPECT_NEAR(both[41], h.expressions[1][41] + h.expressions[6][41] * 32.0 / 63.0, 1e-3);
    EXPECT_NEAR(both[19], h.expressions[1][19] + h.expressions[6][19] * 32.0 / 63.0 + 200.0, 1e-3);
    // Out-of-range selections count as neutral.
    labbra::FapStreamFrame bad;
    bad.mask.set(0);
    bad.viseme = {99, -3, 63, 0};
    for (int n = 3; n <= 68; ++n) EXPECT_EQ(h.resolve(bad)[n], 0.f);
}

TEST(HighLevel, TheFileIsCheckedFieldByField) {
    auto targets = labbra::italianTargets();
    ASSERT_TRUE(targets);
    auto parse = [&](const std::string& json) {
        return labbra::parseHighLevelFaps(json, "h.json", setup().face, setup().rig, *targets);
    };
    std::string visemes, expressions;
    for (int n = 1; n <= 14; ++n)
        visemes += (n > 1 ? "," : "") + ("\"" + std::to_string(n) + "\":{\"name\":\"v\",\"phone\":\"a1\"}");
    for (int n = 1; n <= 6; ++n)
        expressions +=
            (n > 1 ? "," : "") + ("\"" + std::to_string(n) + "\":{\"name\":\"e\",\"faps\":{\"open_jaw\":10}}");
    const std::string head = "{\"format\":\"labbra-high-level-faps\",\"version\":1,";
    EXPECT_TRUE(parse(head + "\"visemes\":{" + visemes + "},\"expressions\":{" + expressions + "}}"));
    auto missing =
        parse(head + "\"visemes\":{\"1\":{\"name\":\"v\",\"phone\":\"a1\"}},\"expressions\":{" + expressions + "}}");
    ASSERT_FALSE(missing);
    EXPECT_NE(missing.error().message.find("h.json: visemes.2: missing"), std::string::npos) << missing.error().message;
    std::string badPhone = visemes;
    badPhone.replace(badPhone.find("a1"), 2, "zz");
    auto phone = parse(head + "\"visemes\":{" + badPhone + "},\"expressions\":{" + expressions + "}}");
    ASSERT_FALSE(phone);
    EXPECT_NE(phone.error().message.find("visemes.1.phone: 'zz' is not in the target table"), std::string::npos)
        << phone.error().message;
    std::string badFap = expressions;
    badFap.replace(badFap.find("open_jaw"), 8, "open_mouth");
    auto fap = parse(head + "\"visemes\":{" + visemes + "},\"expressions\":{" + badFap + "}}");
    ASSERT_FALSE(fap);
    EXPECT_NE(fap.error().message.find("expressions.1.faps.open_mouth: unknown FAP"), std::string::npos)
        << fap.error().message;
}

TEST(HighLevel, ExpressionsShowThroughTheFacesOwnShapesWhereItHasThemAll) {
    // The scanned default head has every shape of the six expressions: joy is its own smile.
    const auto& h = highLevel();
    const auto smile = labbra::findMorphTarget(setup().face, "mouthSmileLeft");
    const auto squint = labbra::findMorphTarget(setup().face, "cheekSquint_R");
    ASSERT_TRUE(smile && squint);
    EXPECT_EQ(setup().face.morphTargets[*smile].name, "mouthSmile_L");
    EXPECT_FLOAT_EQ(h.expressions[1].morphWeights[*smile], 1.f);
    EXPECT_FLOAT_EQ(h.expressions[1].morphWeights[*squint], 0.6f);
    for (int n = 3; n <= 68; ++n) EXPECT_EQ(h.expressions[1][n], 0.f) << n;
    for (int e = 1; e <= 6; ++e)
        EXPECT_TRUE(std::any_of(h.expressions[size_t(e)].morphWeights.begin(),
                                h.expressions[size_t(e)].morphWeights.end(), [](float w) { return w > 0.f; }))
            << h.expressionNames[size_t(e)];
    // At intensity 32 of 63, each weight scales.
    labbra::FapStreamFrame half;
    half.mask.set(1);
    half.expression = {1, 32, 0, 0, 0, 0};
    EXPECT_NEAR(h.resolve(half).morphWeights[*smile], 32.0 / 63.0, 1e-6);
    // A face without them shows the FAPs (MPEG-4's own realisation: the cheeks lift).
    labbra::Face bare = setup().face;
    bare.morphTargets.clear();
    auto fallback = labbra::defaultHighLevelFaps(bare, setup().rig);
    ASSERT_TRUE(fallback) << fallback.error().message;
    EXPECT_EQ(fallback->expressions[1][41], 250.f);
    EXPECT_TRUE(std::all_of(fallback->expressions[1].morphWeights.begin(), fallback->expressions[1].morphWeights.end(),
                            [](float w) { return w == 0.f; }));
    // A .fap stream's FAP 2 plays the shapes as tracks of the animation.
    auto stream = labbra::parseFapStream(
        "2.1 joy 25 2\n" + mask({2}) + "\n0 1 63 0 0 0 0\n" + mask({2}) + "\n1 1 0 0 0 0 0\n", "joy.fap");
    ASSERT_TRUE(stream) << stream.error().message;
    auto animation = labbra::fapStreamAnimation(*stream, h);
    ASSERT_TRUE(animation) << animation.error().message;
    EXPECT_TRUE(animation->drivesOwnShapes());
    EXPECT_FLOAT_EQ(animation->evaluate(0.0).morphWeights[*smile], 1.f);
    EXPECT_FLOAT_EQ(animation->evaluate(0.02).morphWeights[*smile], 0.5f);
    // A weight outside 0..1 is named.
    auto targets = labbra::italianTargets();
    ASSERT_TRUE(targets);
    std::ifstream file(std::string(LABBRA_SOURCE_DIR) + "/engine/data/default_head/high_level.json");
    std::stringstream read;
    read << file.rdbuf();
    std::string text = read.str();
    const std::string at = "\"mouthSmileLeft\": 1";
    ASSERT_NE(text.find(at), std::string::npos);
    text.replace(text.find(at), at.size(), "\"mouthSmileLeft\": 1.5");
    auto bad = labbra::parseHighLevelFaps(text, "h.json", setup().face, setup().rig, *targets);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("h.json: expressions.1.shapes.mouthSmileLeft"), std::string::npos)
        << bad.error().message;
}

TEST(FapPlayback, TheCliPlaysAFapStreamAtItsFrameRate) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "interop";
    fs::remove_all(dir);
    fs::create_directories(dir);
    // The docs/reference/mpeg4.md example: viseme PP fading into aa while the jaw opens, at 25 fps.
    std::string example = "# bilabial release\n2.1 example_pa 10 3\n" + mask({1, 3, 4, 5}) + "\n0 1 10 63 0 0 0 0\n" +
                          mask({1, 3, 4, 5}) + "\n1 1 10 32 0 150 -40 -60\n" + mask({3, 4, 5, 51, 52}) +
                          "\n2 300 -80 -120 -80 -120\n";
    std::ofstream(dir / "pa.fap") << example;
    const std::string cmd = "cd '" + dir.string() + "' && '" + LABBRA_CLI +
                            "' render pa.fap --size 96x96 --supersample 1 --validate -o frames/ > out.txt 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << [&] {
        std::ifstream in(dir / "out.txt");
        std::stringstream s;
        s << in.rdbuf();
        return s.str();
    }();
    int frames = 0;
    for (const auto& e : fs::directory_iterator(dir / "frames")) frames += e.path().extension() == ".png";
    EXPECT_EQ(frames, 3);
    std::ifstream out(dir / "out.txt");
    std::stringstream said;
    said << out.rdbuf();
    EXPECT_NE(said.str().find("3 frames at 10 fps"), std::string::npos) << said.str();
    // FAP 2's joy plays through the scanned head's own shapes (the rig gains them), validated.
    std::ofstream(dir / "joy.fap") << "2.1 joy 25 2\n" + mask({2}) + "\n0 1 63 0 0 0 0\n" + mask({2}) +
                                          "\n1 1 20 0 0 0 0\n";
    const std::string joy = "cd '" + dir.string() + "' && '" + LABBRA_CLI +
                            "' render joy.fap --size 64x64 --supersample 1 --validate -o joy/ > joy.txt 2>&1";
    EXPECT_EQ(std::system(joy.c_str()), 0);
    EXPECT_TRUE(fs::exists(dir / "joy" / "frame_00001.png"));
    // A broken stream: the error names the file and line, nothing is written.
    std::ofstream(dir / "bad.fap") << "2.1 x 25 1\n" + mask({3}) + "\n0 abc\n";
    const std::string bad = "cd '" + dir.string() + "' && '" + LABBRA_CLI + "' render bad.fap -o bad/ > bad.txt 2>&1";
    EXPECT_NE(std::system(bad.c_str()), 0);
    std::ifstream badOut(dir / "bad.txt");
    std::stringstream badSaid;
    badSaid << badOut.rdbuf();
    EXPECT_NE(badSaid.str().find("bad.fap:3: open_jaw (FAP 3) value 'abc'"), std::string::npos) << badSaid.str();
    EXPECT_FALSE(fs::exists(dir / "bad"));
}

// ---------------------------------------------------------------- glTF export

#include <tiny_gltf.h>

#include "labbra/gpu/render.h"
#include "labbra/interop/gltf.h"

namespace {

bool validates(const fs::path& glb, std::string& report) {
    const fs::path modules = LABBRA_NODE_MODULES;
    if (!fs::exists(modules / "gltf-validator" / "package.json")) {
        report = "the Khronos glTF-Validator is not installed in " + modules.string() + " (run .ci/setup)";
        return false;
    }
    const fs::path out = glb.string() + ".report.txt";
    const std::string cmd = "NODE_PATH='" + modules.string() + "' node '" + std::string(LABBRA_SOURCE_DIR) +
                            "/tests/gltf/validate.js' '" + glb.string() + "' > '" + out.string() + "' 2>&1";
    const int status = std::system(cmd.c_str());
    std::ifstream in(out);
    std::stringstream s;
    s << in.rdbuf();
    report = s.str();
    return status == 0;
}

}  // namespace

TEST(GltfExport, TheMorphAnimationValidatesAndReproducesTheEnginesVertices) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    // An animation with translations, rotations (jaw, eyelids, eyeballs, head) and their products.
    std::vector<labbra::FapFrame> frames(25);
    for (int i = 0; i < 25; ++i) {
        const float s = std::sin(0.5f * float(i)), c = std::cos(0.3f * float(i));
        labbra::FapFrame& f = frames[size_t(i)];
        f[3] = 300.f * (0.5f + 0.5f * s);        // open_jaw
        f[5] = -80.f * c;                        // raise_b_midlip
        f[16] = 120.f * s;                       // push_b_lip
        f[53] = f[54] = 70.f * c;                // outer corners
        f[19] = f[20] = i == 12 ? 1024.f : 0.f;  // a blink
        f[23] = f[24] = 6000.f * s;              // gaze
        f[48] = 2500.f * c;                      // head pitch
        f[49] = 3000.f * s;                      // head yaw
    }
    labbra::GltfExportOptions o;
    o.output = (dir / "anim.glb").string();
    o.frames = frames;
    auto summary = labbra::exportGltf(setup().face, setup().rig, o);
    ASSERT_TRUE(summary) << summary.error().message;
    EXPECT_LT(summary->maxErrorMm, 0.15);  // the stated tolerance (docs/interop.md)
    EXPECT_EQ(summary->frames, 25);
    std::string report;
    EXPECT_TRUE(validates(o.output, report)) << report;
    EXPECT_NE(report.find(": 0 errors"), std::string::npos) << report;

    // Read it back independently and play the morph animation at the frame times.
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, o.output)) << err;
    ASSERT_EQ(m.meshes.size(), 1u);
    const tinygltf::Primitive& prim = m.meshes[0].primitives[0];
    // An accessor's floats as glTF defines them: its view, or zeros; then its sparse values.
    auto floats = [&](int accessor) {
        const tinygltf::Accessor& a = m.accessors[size_t(accessor)];
        const size_t components = a.type == TINYGLTF_TYPE_VEC3 ? 3 : 1;
        std::vector<float> out(a.count * components, 0.f);
        auto bytesOf = [&](int view, size_t offset) {
            const tinygltf::BufferView& v = m.bufferViews[size_t(view)];
            return m.buffers[size_t(v.buffer)].data.data() + v.byteOffset + offset;
        };
        if (a.bufferView >= 0) std::memcpy(out.data(), bytesOf(a.bufferView, a.byteOffset), out.size() * sizeof(float));
        if (a.sparse.isSparse) {
            const unsigned char* index = bytesOf(a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset));
            const unsigned char* value = bytesOf(a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset));
            const bool shorts = a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
            uint32_t previous = 0;
            for (int k = 0; k < a.sparse.count; ++k) {
                uint32_t i = 0;
                if (shorts) {
                    uint16_t s16;
                    std::memcpy(&s16, index + 2 * size_t(k), 2);
                    i = s16;
                } else {
                    std::memcpy(&i, index + 4 * size_t(k), 4);
                }
                EXPECT_TRUE(k == 0 || i > previous) << "sparse indices must ascend";
                EXPECT_LT(i, a.count);
                previous = i;
                std::memcpy(&out[i * components], value + size_t(k) * components * sizeof(float),
                            components * sizeof(float));
            }
        }
        return out;
    };
    EXPECT_FALSE(m.accessors[size_t(prim.attributes.at("POSITION"))].minValues.empty());
    const std::vector<float> base = floats(prim.attributes.at("POSITION"));
    std::vector<std::vector<float>> targets;
    size_t sparseTargets = 0;
    for (const auto& t : prim.targets) {
        targets.push_back(floats(t.at("POSITION")));
        sparseTargets += m.accessors[size_t(t.at("POSITION"))].sparse.isSparse;
    }
    // Only the vertices a target moves are stored (docs/interop.md): the lips', not the head's.
    EXPECT_GT(sparseTargets, targets.size() / 2);
    ASSERT_EQ(m.animations.size(), 1u);
    const auto& sampler = m.animations[0].samplers[0];
    const std::vector<float> times = floats(sampler.input), weights = floats(sampler.output);
    ASSERT_EQ(times.size(), 25u);
    ASSERT_EQ(weights.size(), 25u * targets.size());
    double worst = 0;
    for (int f : {0, 5, 12, 19, 24}) {
        EXPECT_NEAR(times[size_t(f)], f / 25.0, 1e-6);
        std::vector<Vec3> positions, normals;
        labbra::deform(setup().rig, frames[size_t(f)], positions, normals);
        for (size_t i = 0; i < positions.size(); ++i) {
            Vec3 p(base[3 * i], base[3 * i + 1], base[3 * i + 2]);
            for (size_t k = 0; k < targets.size(); ++k) {
                const float w = weights[size_t(f) * targets.size() + k];
                p += w * Vec3(targets[k][3 * i], targets[k][3 * i + 1], targets[k][3 * i + 2]);
            }
            worst = std::max(worst, double(length(p - positions[i])));  // mm (the node scales to metres)
        }
    }
    EXPECT_LT(worst, 0.15) << "mm between the glTF morph animation and the engine";
    EXPECT_LE(worst, summary->maxErrorMm + 1e-3);  // the summary's error covers every frame
}

TEST(GltfExport, TheCliExportsSpeechWithItsAudio) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    const std::string cmd =
        "cd '" + dir.string() + "' && '" + LABBRA_CLI + "' export --gltf ciao.glb --say 'Ciao bella' > export.txt 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    EXPECT_TRUE(fs::exists(dir / "ciao.wav"));
    std::string report;
    EXPECT_TRUE(validates(dir / "ciao.glb", report)) << report;
    const std::string bad =
        "cd '" + dir.string() + "' && '" + LABBRA_CLI + "' export --gltf x.gltf --say 'Ciao' > bad.txt 2>&1";
    EXPECT_NE(std::system(bad.c_str()), 0);
    EXPECT_FALSE(fs::exists(dir / "x.gltf"));
}

TEST(GltfFaces, TheDefaultHeadRoundTripsThroughGlbToIdenticalRenders) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    labbra::GltfExportOptions o;
    o.output = (dir / "head.glb").string();
    o.descriptionOutput = (dir / "head.face.json").string();
    ASSERT_TRUE(labbra::exportGltf(setup().face, setup().rig, o));
    std::string report;
    EXPECT_TRUE(validates(o.output, report)) << report;
    labbra::GltfFaceOptions in;
    in.gltfPath = o.output;
    in.descriptionPath = o.descriptionOutput;
    auto face = labbra::loadGltfFace(in);
    ASSERT_TRUE(face) << face.error().message;
    EXPECT_EQ(face->mesh.positions, setup().face.mesh.positions);  // bit for bit
    EXPECT_EQ(face->mesh.indices, setup().face.mesh.indices);
    auto rig = labbra::buildRig(*face);
    ASSERT_TRUE(rig) << rig.error().message;
    labbra::RendererOptions ro;
    ro.validation = true;
    auto renderer = labbra::Renderer::create(ro);
    ASSERT_TRUE(renderer) << renderer.error().message;
    labbra::FapFrame f;
    f[3] = 400.f;
    f[53] = f[54] = 90.f;
    f[31] = f[32] = 150.f;
    labbra::RenderOptions view;
    view.width = view.height = 160;
    auto render = [&](const labbra::Face& x, const labbra::DeformRig& r) {
        EXPECT_TRUE((*renderer)->setMesh(x.mesh));
        EXPECT_TRUE((*renderer)->setRig(r));
        auto image = (*renderer)->renderFrame(f, view);
        EXPECT_TRUE(image);
        return image ? image->rgba : std::vector<uint8_t>{};
    };
    const auto original = render(setup().face, setup().rig);
    const auto reimported = render(*face, *rig);
    ASSERT_FALSE(original.empty());
    EXPECT_TRUE(original == reimported) << "the re-imported head renders differently";
    EXPECT_TRUE((*renderer)->validationMessages().empty());
}

namespace {
// A minimal .glb: positions (metres) and 32-bit triangle indices.
void writeGlb(const fs::path& path, const std::vector<float>& positions, const std::vector<uint32_t>& indices) {
    tinygltf::Model m;
    m.asset.version = "2.0";
    m.buffers.resize(1);
    auto& data = m.buffers[0].data;
    data.resize(positions.size() * 4 + indices.size() * 4);
    std::memcpy(data.data(), positions.data(), positions.size() * 4);
    std::memcpy(data.data() + positions.size() * 4, indices.data(), indices.size() * 4);
    m.bufferViews.resize(2);
    m.bufferViews[0].buffer = 0;
    m.bufferViews[0].byteLength = positions.size() * 4;
    m.bufferViews[1].buffer = 0;
    m.bufferViews[1].byteOffset = positions.size() * 4;
    m.bufferViews[1].byteLength = indices.size() * 4;
    m.accessors.resize(2);
    m.accessors[0].bufferView = 0;
    m.accessors[0].componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    m.accessors[0].type = TINYGLTF_TYPE_VEC3;
    m.accessors[0].count = positions.size() / 3;
    m.accessors[1].bufferView = 1;
    m.accessors[1].componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    m.accessors[1].type = TINYGLTF_TYPE_SCALAR;
    m.accessors[1].count = indices.size();
    tinygltf::Primitive prim;
    prim.attributes["POSITION"] = 0;
    prim.indices = 1;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    m.meshes.resize(1);
    m.meshes[0].primitives.push_back(prim);
    m.nodes.resize(1);
    m.nodes[0].mesh = 0;
    m.scenes.resize(1);
    m.scenes[0].nodes = {0};
    tinygltf::TinyGLTF writer;
    ASSERT_TRUE(writer.WriteGltfSceneToFile(&m, path.string(), true, true, false, true));
}
}  // namespace

std::string readText(const fs::path& path);  // below

namespace {
// The default head's description as feature points only, by vertex index: the rest is derived.
std::string featurePointsOnly() {
    std::string fps = "{\"format\": \"labbra-face-description\", \"version\": 1, \"feature_points\": {";
    int k = 0;
    for (const auto& info : labbra::featurePointTable())
        if (setup().face.hasFeaturePoint(info.id))
            fps += (k++ ? ", " : "") + ("\"" + info.id.toString() + "\": ") +
                   std::to_string(setup().face.description.featurePointVertex[info.id.denseIndex()]);
    return fps + "}}";
}

// The default head exported as labbra writes it (DIR/STEM.glb and DIR/STEM.face.json) and read
// back as a tinygltf model, for a test to turn into what another tool would write; headNode is
// the node of its mesh.
struct ExportedHead {
    tinygltf::Model model;
    int headNode = -1;
    std::string glb, description;
};
ExportedHead exportDefaultHead(const fs::path& dir, const std::string& stem) {
    ExportedHead e;
    labbra::GltfExportOptions o;
    e.glb = o.output = (dir / (stem + ".glb")).string();
    e.description = o.descriptionOutput = (dir / (stem + ".face.json")).string();
    if (auto st = labbra::exportGltf(setup().face, setup().rig, o); !st) {
        ADD_FAILURE() << st.error().message;
        return e;
    }
    tinygltf::TinyGLTF io;
    std::string err, warn;
    if (!io.LoadBinaryFromFile(&e.model, &err, &warn, e.glb)) {
        ADD_FAILURE() << err;
        return e;
    }
    for (size_t i = 0; i < e.model.nodes.size(); ++i)
        if (e.model.nodes[i].mesh >= 0) e.headNode = int(i);
    return e;
}
}  // namespace

// A head as game assets ship it: under an armature that moves, turns and scales it, or skinned to
// a root joint (the mesh node's own transform then does not count, glTF 2.0 3.7.3). It must load
// where it stands in the scene, in millimetres, and render framed as the default head.
TEST(GltfFaces, NodeTransformsAndSkinsPlaceTheHeadWhereItStands) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    const ExportedHead exported = exportDefaultHead(dir, "placed_source");
    ASSERT_GE(exported.headNode, 0);
    // Feature points only (vertex indices): the pivots are derived, not given in some frame.
    std::ofstream(dir / "placed.face.json") << featurePointsOnly();
    const double pi = 3.14159265358979323846;

    struct Variant {
        const char* name;
        Vec3 shiftMm;
    };
    for (const Variant variant :
         {Variant{"armature", {40.f, 1600.f, -300.f}}, Variant{"skinned", {0.f, 1600.f, 0.f}}}) {
        tinygltf::Model m = exported.model;
        tinygltf::TinyGLTF io;
        const int faceNode = exported.headNode;
        tinygltf::Node& head = m.nodes[size_t(faceNode)];
        tinygltf::Node parent;
        if (std::string(variant.name) == "armature") {
            // Armature: T * Rx(90) * S(0.01); the head under it: Rx(-90) * S(0.1). Together T * S(0.001).
            parent.name = "Armature";
            parent.translation = {0.04, 1.6, -0.3};
            parent.rotation = {std::sin(pi / 4), 0, 0, std::cos(pi / 4)};
            parent.scale = {0.01, 0.01, 0.01};
            head.rotation = {-std::sin(pi / 4), 0, 0, std::cos(pi / 4)};
            head.scale = {0.1, 0.1, 0.1};
        } else {
            // A root joint at 1.6 m holding the millimetre mesh; the mesh node's own transform is
            // nonsense, as it must be ignored.
            parent.name = "Root";
            parent.translation = {0, 1.6, 0};
            parent.scale = {0.001, 0.001, 0.001};
            head.translation = {5, 5, 5};
            const size_t n =
                m.accessors[size_t(m.meshes[size_t(head.mesh)].primitives[0].attributes["POSITION"])].count;
            auto& data = m.buffers[0].data;
            while (data.size() % 4) data.push_back(0);
            const size_t jointsAt = data.size();
            data.resize(jointsAt + n * 4, 0);  // JOINTS_0: four unsigned bytes, all joint 0
            const size_t weightsAt = data.size();
            data.resize(weightsAt + n * 16, 0);
            for (size_t v = 0; v < n; ++v) {
                const float one = 1.f;
                std::memcpy(data.data() + weightsAt + v * 16, &one, 4);
            }
            for (const auto& [at, length] : {std::pair(jointsAt, n * 4), std::pair(weightsAt, n * 16)}) {
                tinygltf::BufferView view;
                view.buffer = 0;
                view.byteOffset = at;
                view.byteLength = length;
                m.bufferViews.push_back(view);
            }
            tinygltf::Accessor joints, weights;
            joints.bufferView = int(m.bufferViews.size()) - 2;
            joints.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
            joints.type = TINYGLTF_TYPE_VEC4;
            joints.count = n;
            weights.bufferView = int(m.bufferViews.size()) - 1;
            weights.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
            weights.type = TINYGLTF_TYPE_VEC4;
            weights.count = n;
            m.accessors.push_back(joints);
            m.accessors.push_back(weights);
            auto& prim = m.meshes[size_t(head.mesh)].primitives[0];
            prim.attributes["JOINTS_0"] = int(m.accessors.size()) - 2;
            prim.attributes["WEIGHTS_0"] = int(m.accessors.size()) - 1;
            tinygltf::Skin skin;
            skin.joints = {int(m.nodes.size())};  // the parent, added below
            m.skins.push_back(skin);
            head.skin = 0;
        }
        parent.children = {faceNode};
        m.nodes.push_back(parent);
        m.scenes[0].nodes = {int(m.nodes.size()) - 1};
        const fs::path glb = dir / (std::string("placed_") + variant.name + ".glb");
        ASSERT_TRUE(io.WriteGltfSceneToFile(&m, glb.string(), true, true, false, true));

        labbra::GltfFaceOptions in;
        in.gltfPath = glb.string();
        in.descriptionPath = (dir / "placed.face.json").string();
        auto face = labbra::loadGltfFace(in);
        ASSERT_TRUE(face) << variant.name << ": " << face.error().message;
        double worst = 0;
        for (size_t i = 0; i < face->mesh.positions.size(); ++i) {
            const Vec3 d = face->mesh.positions[i] - (setup().face.mesh.positions[i] + variant.shiftMm);
            worst = std::max({worst, double(std::fabs(d.x)), double(std::fabs(d.y)), double(std::fabs(d.z))});
        }
        EXPECT_LT(worst, 0.01) << variant.name << ": mm off where the scene puts the vertex";
        // Framed by its feature points, it renders as the default head does.
        auto placed = labbra::makeFaceRenderer(*face, true);
        ASSERT_TRUE(placed) << placed.error().message;
        auto original = labbra::makeFaceRenderer(setup().face, true);
        ASSERT_TRUE(original);
        labbra::RenderOptions view;
        view.width = view.height = 160;
        auto a = original->renderer->renderFrame({}, view), b = placed->renderer->renderFrame({}, view);
        ASSERT_TRUE(a && b);
        double sum = 0;
        for (size_t i = 0; i < a->rgba.size(); ++i) sum += std::abs(int(a->rgba[i]) - int(b->rgba[i]));
        EXPECT_LT(sum / double(a->rgba.size()), 0.5) << variant.name;
        EXPECT_TRUE(placed->renderer->validationMessages().empty());
    }
}

// A game avatar's file holds many meshes: the head's parts are taken by their names, the body
// left out, and errors say which meshes were chosen.
TEST(GltfFaces, TheHeadsMeshesAreChosenByNameAndMerged) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    const ExportedHead exported = exportDefaultHead(dir, "avatar");
    ASSERT_GE(exported.headNode, 0);
    tinygltf::Model m = exported.model;
    tinygltf::TinyGLTF io;
    const int headNode = exported.headNode;
    m.nodes[size_t(headNode)].name = "Wolf3D_Head";
    // A tetrahedron (metres) as another mesh, named as the caller says, appended to the file;
    // one a side of a size `size` at (x, y, z) for each x of `xs`, all in that one mesh.
    auto addTetrahedron = [&](const std::string& name, float y, std::vector<float> xs = {0.f}, float size = 0.05f,
                              float z = 0.f) {
        std::vector<float> p;
        std::vector<uint32_t> t;
        for (float x : xs) {
            const auto base = uint32_t(p.size() / 3);
            for (float c : {x, y, z, x + size, y, z, x, y + size, z, x, y, z + size}) p.push_back(c);
            for (uint32_t k : {0u, 2u, 1u, 0u, 1u, 3u, 0u, 3u, 2u, 1u, 2u, 3u}) t.push_back(base + k);
        }
        auto& data = m.buffers[0].data;
        while (data.size() % 4) data.push_back(0);
        const size_t at = data.size();
        data.resize(at + p.size() * 4 + t.size() * 4);
        std::memcpy(data.data() + at, p.data(), p.size() * 4);
        std::memcpy(data.data() + at + p.size() * 4, t.data(), t.size() * 4);
        tinygltf::BufferView pv, iv;
        pv.buffer = iv.buffer = 0;
        pv.byteOffset = at;
        pv.byteLength = p.size() * 4;
        iv.byteOffset = at + p.size() * 4;
        iv.byteLength = t.size() * 4;
        m.bufferViews.push_back(pv);
        m.bufferViews.push_back(iv);
        tinygltf::Accessor pa, ia;
        pa.bufferView = int(m.bufferViews.size()) - 2;
        pa.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        pa.type = TINYGLTF_TYPE_VEC3;
        pa.count = p.size() / 3;
        pa.minValues = {*std::min_element(xs.begin(), xs.end()), y, z};
        pa.maxValues = {*std::max_element(xs.begin(), xs.end()) + size, y + size, z + size};
        ia.bufferView = int(m.bufferViews.size()) - 1;
        ia.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        ia.type = TINYGLTF_TYPE_SCALAR;
        ia.count = t.size();
        m.accessors.push_back(pa);
        m.accessors.push_back(ia);
        tinygltf::Primitive prim;
        prim.attributes["POSITION"] = int(m.accessors.size()) - 2;
        prim.indices = int(m.accessors.size()) - 1;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        tinygltf::Mesh mesh;
        mesh.name = name;
        mesh.primitives.push_back(prim);
        m.meshes.push_back(mesh);
        tinygltf::Node node;
        node.name = name;
        node.mesh = int(m.meshes.size()) - 1;
        m.nodes.push_back(node);
        m.scenes[0].nodes.push_back(int(m.nodes.size()) - 1);
    };
    addTetrahedron("Wolf3D_Body", -0.5f);
    const fs::path withBody = dir / "avatar_body.glb";
    ASSERT_TRUE(io.WriteGltfSceneToFile(&m, withBody.string(), true, true, false, true));

    labbra::GltfFaceOptions in;
    in.gltfPath = withBody.string();
    in.descriptionPath = exported.description;
    labbra::GltfFaceSummary summary;
    auto face = labbra::loadGltfFace(in, &summary);
    ASSERT_TRUE(face) << face.error().message;
    EXPECT_EQ(face->mesh.positions, setup().face.mesh.positions);  // the head alone, bit for bit
    ASSERT_GE(summary.derived.size(), 2u);
    EXPECT_NE(summary.derived[0].find("meshes: 'Wolf3D_Head'"), std::string::npos) << summary.derived[0];
    EXPECT_NE(summary.derived[1].find("left out: 'Wolf3D_Body'"), std::string::npos) << summary.derived[1];
    // The body alone does not fit the head's description: the error says which mesh it read.
    in.meshes = {"Wolf3D_Body"};
    auto body = labbra::loadGltfFace(in);
    ASSERT_FALSE(body);
    EXPECT_NE(body.error().message.find("meshes: 'Wolf3D_Body'"), std::string::npos) << body.error().message;
    EXPECT_NE(body.error().message.find("4 vertices"), std::string::npos) << body.error().message;
    in.meshes = {"Nope"};
    auto nope = labbra::loadGltfFace(in);
    ASSERT_FALSE(nope);
    EXPECT_NE(nope.error().message.find("no mesh named 'Nope'; the nodes with a mesh are 'Wolf3D_Head'"),
              std::string::npos)
        << nope.error().message;
    // Teeth as a mesh of their own join the head, after it: its indices keep their meaning.
    addTetrahedron("Wolf3D_Teeth", -0.01f);
    const fs::path withTeeth = dir / "avatar_teeth.glb";
    ASSERT_TRUE(io.WriteGltfSceneToFile(&m, withTeeth.string(), true, true, false, true));
    std::ofstream(dir / "avatar_points.face.json") << featurePointsOnly();
    in.gltfPath = withTeeth.string();
    in.descriptionPath = (dir / "avatar_points.face.json").string();
    in.meshes.clear();
    auto merged = labbra::loadGltfFace(in, &summary);
    ASSERT_TRUE(merged) << merged.error().message;
    const size_t n = setup().face.mesh.vertexCount();
    ASSERT_EQ(merged->mesh.vertexCount(), n + 4);
    EXPECT_TRUE(std::equal(setup().face.mesh.positions.begin(), setup().face.mesh.positions.end(),
                           merged->mesh.positions.begin()));
    EXPECT_NEAR(merged->mesh.positions[n].y, -10.f, 1e-4f);
    EXPECT_EQ(merged->mesh.indices.size(), setup().face.mesh.indices.size() + 12);
    EXPECT_NE(summary.derived[0].find("'Wolf3D_Head' (node " + std::to_string(headNode) + "), 'Wolf3D_Teeth'"),
              std::string::npos)
        << summary.derived[0];
    // `labbra rig` says what was taken and derived, and what a jaw opening does to the lips.
    const std::string cli = "cd '" + dir.string() + "' && '" + LABBRA_CLI + "' ";
    ASSERT_EQ(
        std::system((cli + "rig avatar_teeth.glb avatar_points.face.json --report rig.json > rig.txt 2>&1").c_str()), 0)
        << readText(dir / "rig.txt");
    const std::string text = readText(dir / "rig.txt");
    for (const char* line :
         {"meshes: 'Wolf3D_Head'", "left out: 'Wolf3D_Body'", "pivot jaw_hinge at", "open_jaw 500 opens the lips by"})
        EXPECT_NE(text.find(line), std::string::npos) << line << "\n" << text;
    const auto report = nlohmann::json::parse(readText(dir / "rig.json"));
    EXPECT_EQ(report["vertices"], n + 4);
    EXPECT_GT(report["region_vertices"]["lower_lip"].get<int>(), 100);
    EXPECT_GT(report["open_jaw_500_lip_opening_mm"].get<double>(), 3.0);
    EXPECT_TRUE(report["warnings"].empty()) << report["warnings"].dump();
    EXPECT_NE(std::system((cli + "rig avatar_teeth.glb avatar_points.face.json --mesh Nope > rig.txt 2>&1").c_str()),
              0);
    EXPECT_NE(readText(dir / "rig.txt").find("no mesh named 'Nope'"), std::string::npos) << readText(dir / "rig.txt");
    // Both eyes in one mesh ("Eyes"): each vertex goes to its own side's eyeball, not the whole
    // mesh to one. (Two small tetrahedra in front of the pupils, 4 mm a side.)
    const labbra::Vec3 pupilL = setup().face.featurePoint({3, 5}), pupilR = setup().face.featurePoint({3, 6});
    addTetrahedron("Eyes", pupilL.y * 1e-3f, {pupilL.x * 1e-3f, pupilR.x * 1e-3f - 0.004f}, 0.004f,
                   pupilL.z * 1e-3f + 0.002f);
    const fs::path withEyes = dir / "avatar_eyes.glb";
    ASSERT_TRUE(io.WriteGltfSceneToFile(&m, withEyes.string(), true, true, false, true));
    in.gltfPath = withEyes.string();
    auto eyes = labbra::loadGltfFace(in, &summary);
    ASSERT_TRUE(eyes) << eyes.error().message;
    bool said = false;
    for (const std::string& line : summary.derived)
        said =
            said || line.find("'Eyes Eyes': both eyeballs, 4 vertices the left's, 4 the right's") != std::string::npos;
    EXPECT_TRUE(said) << ::testing::PrintToString(summary.derived);
    const auto& d = eyes->description;
    for (size_t v = n + 4; v < n + 12; ++v)
        EXPECT_EQ(d.regionNames[d.vertexRegion[v]], v < n + 8 ? "eyeball_l" : "eyeball_r") << v;
}

// gltfpack quantises positions (KHR_mesh_quantization: normalised 16-bit integers, dequantised by
// the node's transform) and may compress the buffers (EXT_meshopt_compression).
TEST(GltfFaces, QuantisedPositionsLoadAndCompressedFilesAreNamed) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    const ExportedHead exported = exportDefaultHead(dir, "quantised_source");
    ASSERT_GE(exported.headNode, 0);
    tinygltf::Model m = exported.model;
    tinygltf::TinyGLTF io;
    const int headNode = exported.headNode;
    const auto& positions = setup().face.mesh.positions;
    Vec3 lo = positions[0], hi = positions[0];
    for (const Vec3& p : positions) {
        lo = Vec3(std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z));
        hi = Vec3(std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z));
    }
    const Vec3 centre = 0.5f * (lo + hi);
    const double half = 0.5 * std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    auto& data = m.buffers[0].data;
    while (data.size() % 4) data.push_back(0);
    const size_t at = data.size();
    data.resize(at + positions.size() * 8, 0);  // SHORT x 3, padded to 8 bytes a vertex
    for (size_t i = 0; i < positions.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const double v = (c == 0   ? positions[i].x - centre.x
                              : c == 1 ? positions[i].y - centre.y
                                       : positions[i].z - centre.z) /
                             half;
            const auto q = int16_t(std::lround(v * 32767.0));
            std::memcpy(data.data() + at + i * 8 + size_t(c) * 2, &q, 2);
        }
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = at;
    view.byteLength = positions.size() * 8;
    view.byteStride = 8;
    m.bufferViews.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = int(m.bufferViews.size()) - 1;
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_SHORT;
    accessor.normalized = true;
    accessor.type = TINYGLTF_TYPE_VEC3;
    accessor.count = positions.size();
    accessor.minValues = {-1, -1, -1};
    accessor.maxValues = {1, 1, 1};
    m.accessors.push_back(accessor);
    tinygltf::Node& head = m.nodes[size_t(headNode)];
    m.meshes[size_t(head.mesh)].primitives[0].attributes["POSITION"] = int(m.accessors.size()) - 1;
    head.translation = {centre.x * 0.001, centre.y * 0.001, centre.z * 0.001};
    head.scale = {half * 0.001, half * 0.001, half * 0.001};
    m.extensionsUsed = {"KHR_mesh_quantization"};
    m.extensionsRequired = {"KHR_mesh_quantization"};
    const fs::path quantised = dir / "quantised.glb";
    ASSERT_TRUE(io.WriteGltfSceneToFile(&m, quantised.string(), true, true, false, true));
    labbra::GltfFaceOptions in;
    in.gltfPath = quantised.string();
    in.descriptionPath = exported.description;
    auto face = labbra::loadGltfFace(in);
    ASSERT_TRUE(face) << face.error().message;
    double worst = 0;
    for (size_t i = 0; i < positions.size(); ++i) {
        const Vec3 d = face->mesh.positions[i] - positions[i];
        worst = std::max({worst, double(std::fabs(d.x)), double(std::fabs(d.y)), double(std::fabs(d.z))});
    }
    EXPECT_LT(worst, half / 32767.0 + 1e-3) << "mm: no more than half a quantisation step, and float rounding";

    // gltfpack's compression is decoded (avatar_test: a compressed avatar); Draco is not, and is
    // refused by name before the buffers are read.
    m.extensionsUsed = {"KHR_mesh_quantization", "KHR_draco_mesh_compression"};
    m.extensionsRequired = {"KHR_mesh_quantization", "KHR_draco_mesh_compression"};
    const fs::path compressed = dir / "compressed.glb";
    ASSERT_TRUE(io.WriteGltfSceneToFile(&m, compressed.string(), true, true, false, true));
    in.gltfPath = compressed.string();
    auto refused = labbra::loadGltfFace(in);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find("compressed.glb: the file requires KHR_draco_mesh_compression"),
              std::string::npos)
        << refused.error().message;
}

TEST(GltfFaces, BadFacesGetClearErrors) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    labbra::GltfFaceOptions in;
    in.gltfPath = (dir / "missing.glb").string();
    in.descriptionPath = (dir / "head.face.json").string();
    auto missing = labbra::loadGltfFace(in);
    ASSERT_FALSE(missing);
    EXPECT_NE(missing.error().message.find("missing.glb: no such file"), std::string::npos);
    std::ofstream(dir / "garbage.glb") << "not a glb at all";
    in.gltfPath = (dir / "garbage.glb").string();
    auto garbage = labbra::loadGltfFace(in);
    ASSERT_FALSE(garbage);
    EXPECT_NE(garbage.error().message.find("garbage.glb: not a readable glTF file"), std::string::npos)
        << garbage.error().message;
    // A description for another mesh.
    labbra::GltfExportOptions o;
    o.output = (dir / "head2.glb").string();
    ASSERT_TRUE(labbra::exportGltf(setup().face, setup().rig, o));
    std::ofstream(dir / "small.face.json") << R"({"format": "labbra-face-description"})";
    in.gltfPath = o.output;
    in.descriptionPath = (dir / "small.face.json").string();
    auto wrong = labbra::loadGltfFace(in);
    ASSERT_FALSE(wrong);
    EXPECT_NE(wrong.error().message.find("small.face.json"), std::string::npos) << wrong.error().message;
    // Geometry: three triangles on one edge; a degenerate triangle; an index out of range.
    const std::vector<float> p = {0, 0, 0, 0.01f, 0, 0, 0, 0.01f, 0, 0, 0, 0.01f, 0, -0.01f, 0};
    struct Case {
        std::vector<uint32_t> indices;
        const char* expected;
    };
    const Case cases[] = {
        {{0, 1, 2, 1, 0, 3, 0, 1, 4}, "not manifold: the edge between vertices 0 and 1 is shared by 3 triangles"},
        {{0, 1, 2, 0, 0, 3}, "triangle 1 is degenerate"},
        {{0, 1, 2, 0, 1, 9}, "triangle 1 uses vertex 9, but the mesh has 5"}};
    for (const Case& c : cases) {
        writeGlb(dir / "bad_geometry.glb", p, c.indices);
        in.gltfPath = (dir / "bad_geometry.glb").string();
        auto r = labbra::loadGltfFace(in);
        ASSERT_FALSE(r);
        EXPECT_NE(r.error().message.find(c.expected), std::string::npos) << r.error().message;
    }
}

TEST(GltfFaces, TheCliPosesAnImportedFaceLikeTheOriginal) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    const std::string cli = "cd '" + dir.string() + "' && '" + LABBRA_CLI + "' ";
    ASSERT_EQ(
        std::system((cli + "export --gltf cli_head.glb --face-description cli_head.face.json > e.txt 2>&1").c_str()),
        0);
    ASSERT_EQ(
        std::system(
            (cli + "pose --face cli_head.glb cli_head.face.json --fap open_jaw=500 --size 96x96 -o a.png > p.txt 2>&1")
                .c_str()),
        0);
    ASSERT_EQ(std::system((cli + "pose --fap open_jaw=500 --size 96x96 -o b.png > q.txt 2>&1").c_str()), 0);
    std::ifstream a(dir / "a.png", std::ios::binary), b(dir / "b.png", std::ios::binary);
    std::stringstream sa, sb;
    sa << a.rdbuf();
    sb << b.rdbuf();
    EXPECT_GT(sa.str().size(), 1000u);
    EXPECT_EQ(sa.str(), sb.str());
    // The lips' protrusion moves by the motion measured on the scan (mouthRollLower/Upper): the
    // description carries it, so the imported face rolls its lips the same.
    ASSERT_EQ(std::system((cli + "pose --face cli_head.glb cli_head.face.json --fap push_b_lip=-300 --fap "
                                 "push_t_lip=200 --size 96x96 -o c.png > r.txt 2>&1")
                              .c_str()),
              0);
    ASSERT_EQ(std::system(
                  (cli + "pose --fap push_b_lip=-300 --fap push_t_lip=200 --size 96x96 -o d.png > s.txt 2>&1").c_str()),
              0);
    std::ifstream c(dir / "c.png", std::ios::binary), d(dir / "d.png", std::ios::binary);
    std::stringstream sc, sd;
    sc << c.rdbuf();
    sd << d.rdbuf();
    EXPECT_EQ(sc.str(), sd.str());
}

TEST(GltfFaces, MeasuredMotionsInADescriptionParseOrNameTheirMistake) {
    auto ok = labbra::parseMeasuredMotions(
        R"({"measured_motions": [{"fap": 17, "shape": "mouthRollUpper", "vertices": [0, 2], "mm_per_mm": [1, 0, 0, 0, -1, 0.5]}]})",
        "d.json", 3);
    ASSERT_TRUE(ok) << ok.error().message;
    ASSERT_EQ(ok->size(), 1u);
    EXPECT_EQ((*ok)[0].fapNumber, 17);
    EXPECT_EQ((*ok)[0].perMm.size(), 3u);
    EXPECT_EQ((*ok)[0].perMm[2].z, 0.5f);
    EXPECT_EQ((*ok)[0].perMm[1].x, 0.f);
    auto none = labbra::parseMeasuredMotions(R"({"format": "labbra-face-description"})", "d.json", 3);
    ASSERT_TRUE(none);
    EXPECT_TRUE(none->empty());
    const std::pair<const char*, const char*> bad[] = {
        {R"({"measured_motions": {}})", "d.json: measured_motions: expected an array"},
        {R"({"measured_motions": [{"fap": 2, "shape": "x", "vertices": [], "mm_per_mm": []}]})", "[0].fap"},
        {R"({"measured_motions": [{"fap": 16, "vertices": [], "mm_per_mm": []}]})", "[0].shape"},
        {R"({"measured_motions": [{"fap": 16, "shape": "x", "vertices": [1], "mm_per_mm": [0, 0]}]})", "[0].mm_per_mm"},
        {R"({"measured_motions": [{"fap": 16, "shape": "x", "vertices": [2, 1], "mm_per_mm": [0, 0, 0, 0, 0, 0]}]})",
         "[0].vertices[1]"},
        {R"({"measured_motions": [{"fap": 16, "shape": "x", "vertices": [3], "mm_per_mm": [0, 0, 0]}]})",
         "[0].vertices[0]"},
        {R"({"measured_motions": [{"fap": 16, "shape": "x", "vertices": [0], "mm_per_mm": [0, "a", 0]}]})",
         "[0].mm_per_mm[1]"},
        {R"({"measured_motions": [{"fap": 16, "shape": "x", "vertices": [], "mm_per_mm": [], "w": 1}]})", "[0].w"},
    };
    for (const auto& [text, expected] : bad) {
        auto r = labbra::parseMeasuredMotions(text, "d.json", 3);
        ASSERT_FALSE(r) << text;
        EXPECT_NE(r.error().message.find(expected), std::string::npos) << r.error().message;
    }
}

std::string readText(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// --face works on every command that makes a face, not only pose; a missing head is named.
TEST(GltfFaces, EveryCommandTakesAGltfFace) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf_every";
    fs::create_directories(dir);
    const std::string cli = "cd '" + dir.string() + "' && '" + LABBRA_CLI + "' ";
    ASSERT_EQ(std::system((cli + "export --gltf head.glb --face-description head.face.json > e.txt 2>&1").c_str()), 0);
    const std::string face = " --face head.glb head.face.json ";
    for (const std::string& command :
         {"say" + face + "ciao --size 96x96 -o say.mp4", "render" + face + "--demo 0.4 --size 96x96 -o render.mp4",
          "export" + face + "--say ciao --gltf again.glb",
          "evaluate lipreading" + face +
              "--consonants p,t --vowels a --repetitions 2 --size 96 --small-size 48 --conditions front -o lr"}) {
        SCOPED_TRACE(command);
        EXPECT_EQ(std::system((cli + command + " > out.txt 2>&1").c_str()), 0) << readText(dir / "out.txt");
    }
    for (const char* file : {"say.mp4", "render.mp4", "again.glb", "lr/report.json"})
        EXPECT_GT(fs::exists(dir / file) ? fs::file_size(dir / file) : 0u, 1000u) << file;
    for (const char* command : {"say ciao --face nowhere.glb head.face.json -o x.mp4",
                                "render --face head.glb nowhere.json --demo 0.4 -o x.mp4",
                                "say --face head.glb head.face.json --mesh nowhere ciao -o x.mp4"}) {
        EXPECT_NE(std::system((cli + command + " > err.txt 2>&1").c_str()), 0) << command;
        EXPECT_NE(readText(dir / "err.txt").find("nowhere"), std::string::npos) << readText(dir / "err.txt");
        EXPECT_FALSE(fs::exists(dir / "x.mp4"));
    }
}

TEST(GltfFaces, AFaceWithOnlyFeaturePointsGetsRegionsPivotsAndZonesAndAnimates) {
    const fs::path dir = fs::path(LABBRA_BINARY_DIR) / "test-output" / "gltf";
    fs::create_directories(dir);
    // Another head: the procedural one (the rig's region template) stretched, shifted and with
    // its vertices renumbered, as a plain glTF in metres, with a description that gives only
    // feature points (half as vertex indices, half as positions). The automatic rigging must give
    // back the template's own regions; what it makes of the scanned head is scanned_head_test's.
    const labbra::Face& original = labbra::test::proceduralHead().face;
    const size_t n = original.mesh.vertexCount();
    std::vector<uint32_t> order(n);  // new index -> old index
    for (size_t i = 0; i < n; ++i) order[i] = uint32_t(i);
    std::mt19937 rng(7);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<uint32_t> newIndex(n);
    for (size_t i = 0; i < n; ++i) newIndex[order[i]] = uint32_t(i);
    auto transform = [](Vec3 p) { return Vec3(0.92f * p.x + 3.f, 1.05f * p.y - 2.f, 0.95f * p.z + 5.f); };
    std::vector<float> positions;
    for (size_t i = 0; i < n; ++i) {
        const Vec3 p = transform(original.mesh.positions[order[i]]) * 0.001f;
        positions.insert(positions.end(), {p.x, p.y, p.z});
    }
    std::vector<uint32_t> indices;
    for (uint32_t v : original.mesh.indices) indices.push_back(newIndex[v]);
    const fs::path glb = dir / "other_head.glb";
    writeGlb(glb, positions, indices);
    std::string fps = "{\"format\": \"labbra-face-description\", \"version\": 1, \"feature_points\": {";
    int k = 0;
    int given = 0;
    for (const auto& info : labbra::featurePointTable()) {
        if (!original.hasFeaturePoint(info.id)) continue;
        // Leave out the tongue, teeth and ear points: a scanned head often lacks them.
        if (info.id.group == 6 || info.id.group == 9 || info.id.group == 10) continue;
        ++given;
        const uint32_t old = uint32_t(original.description.featurePointVertex[info.id.denseIndex()]);
        fps += (k ? ", " : "") + ("\"" + info.id.toString() + "\": ");
        if (k++ % 2 == 0) {
            fps += std::to_string(newIndex[old]);
        } else {
            // the position as the file stores it (metres -> mm), so it snaps to that very vertex
            const float* p = &positions[3 * newIndex[old]];
            char buf[128];
            std::snprintf(buf, sizeof buf, "[%.9g, %.9g, %.9g]", double(p[0] * 1000.0), double(p[1] * 1000.0),
                          double(p[2] * 1000.0));
            fps += buf;
        }
    }
    fps += "}, \"parts\": {\"upper_teeth\": [";
    // The user labels the upper teeth themselves.
    int labelled = 0;
    const int upperTeeth = original.description.findRegion("upper_teeth");
    for (size_t i = 0; i < n; ++i)
        if (original.description.vertexRegion[order[i]] == upperTeeth)
            fps += (labelled++ ? ", " : "") + std::to_string(i);
    fps += "]}}";
    std::ofstream(dir / "other_head.face.json") << fps;

    labbra::GltfFaceOptions in;
    in.gltfPath = glb.string();
    in.descriptionPath = (dir / "other_head.face.json").string();
    labbra::GltfFaceSummary summary;
    auto face = labbra::loadGltfFace(in, &summary);
    ASSERT_TRUE(face) << face.error().message;
    ASSERT_GE(summary.derived.size(), 4u);
    bool placedReported = false;
    for (const auto& line : summary.derived)
        placedReported = placedReported || line.find("placed by the warp") != std::string::npos;
    EXPECT_TRUE(placedReported);
    EXPECT_GT(labelled, 10);
    bool partsReported = false;
    for (const auto& line : summary.derived)
        partsReported = partsReported || line.find("labelled by the description's parts") != std::string::npos;
    EXPECT_TRUE(partsReported);
    EXPECT_LT(given, 84);
    for (const auto& info : labbra::featurePointTable())
        if (original.hasFeaturePoint(info.id)) {
            EXPECT_TRUE(face->hasFeaturePoint(info.id)) << info.id.toString();
        }
    for (const auto& line : summary.derived) std::printf("derived: %s\n", line.c_str());
    // The regions match the original's on (nearly) every vertex.
    size_t same = 0;
    for (size_t i = 0; i < n; ++i)
        same += face->description.regionNames[face->description.vertexRegion[i]] ==
                original.description.regionNames[original.description.vertexRegion[order[i]]];
    EXPECT_GT(double(same) / double(n), 0.99) << same << " of " << n;
    // It animates: the jaw moves the chin down by the FAP's amount in this face's units.
    auto rig = labbra::buildRig(*face);
    ASSERT_TRUE(rig) << rig.error().message;
    labbra::FapFrame f;
    f[3] = 400.f;
    std::vector<Vec3> moved, normals;
    labbra::deform(*rig, f, moved, normals);
    const size_t chin = size_t(face->description.featurePointVertex[labbra::FeaturePointId{2, 1}.denseIndex()]);
    const float drop = face->mesh.positions[chin].y - moved[chin].y;
    EXPECT_NEAR(drop, 400.f * face->fapu.mnsMm, 0.05f * 400.f * face->fapu.mnsMm);
    labbra::RendererOptions ro;
    ro.validation = true;
    auto renderer = labbra::Renderer::create(ro);
    ASSERT_TRUE(renderer);
    ASSERT_TRUE((*renderer)->setMesh(face->mesh));
    ASSERT_TRUE((*renderer)->setRig(*rig));
    labbra::RenderOptions view;
    view.width = view.height = 256;
    f[53] = f[54] = 80.f;
    auto image = (*renderer)->renderFrame(f, view);
    ASSERT_TRUE(image);
    EXPECT_TRUE(labbra::writePng(*image, (dir / "other_head.png").string()));
    EXPECT_TRUE((*renderer)->validationMessages().empty());
}
