// The vendored ICT head: its files against the converter's checksums, the packed-file decoders,
// and the automatic rigging measured against the kit's own shapes (docs/ict_head.md).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "face/packed_mesh.h"
#include "labbra/face/deform.h"
#include "labbra/face/scanned_head.h"
#include "labbra/util/files.h"
#include "test_support.h"
#include "util/sha256.h"

namespace {

namespace fs = std::filesystem;
using labbra::Vec3;
const std::string kData = std::string(LABBRA_SOURCE_DIR) + "/engine/data/ict_head";

float distance(Vec3 a, Vec3 b) { return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z)); }

TEST(VendoredHead, EveryFileMatchesTheChecksumTheConverterRecorded) {
    auto text = labbra::readFile(kData + "/manifest.json");
    ASSERT_TRUE(text.ok()) << text.error().message;
    const auto manifest = nlohmann::json::parse(*text);
    size_t bytes = 0;
    std::set<std::string> listed;
    for (const auto& [name, entry] : manifest["files"].items()) {
        auto file = labbra::readFile(kData + "/" + name);
        ASSERT_TRUE(file.ok()) << file.error().message;
        EXPECT_EQ(labbra::sha256Hex(*file), entry["sha256"].get<std::string>()) << name;
        EXPECT_EQ(file->size(), entry["bytes"].get<size_t>()) << name;
        bytes += file->size();
        listed.insert(name);
    }
    // Every shape the manifest names is a listed file, and nothing in the folder is unlisted
    // (the licence and the manifest itself excepted).
    for (const auto& [name, shape] : manifest["shapes"].items()) EXPECT_TRUE(listed.count(shape["file"].get<std::string>())) << name;
    for (const auto& entry : fs::recursive_directory_iterator(kData)) {
        if (!entry.is_regular_file()) continue;
        const std::string rel = fs::relative(entry.path(), kData).string();
        if (rel == "manifest.json" || rel == "LICENSE") continue;
        EXPECT_TRUE(listed.count(rel)) << rel << " is not in the manifest";
    }
    EXPECT_LT(bytes, size_t(6) << 20);  // the vendored head stays compact
    auto licence = labbra::readFile(kData + "/LICENSE");
    ASSERT_TRUE(licence.ok());
    EXPECT_NE(licence->find("Copyright (c) 2020 USC Institute for Creative Technologies"), std::string::npos);
}

TEST(VendoredHead, TheEmbeddedFilesAreTheVendoredOnesAndADamagedFileIsRefusedByName) {
    labbra::ScannedHeadOptions fromFolder;
    fromFolder.dataDirectory = kData;
    auto a = labbra::makeScannedHead(fromFolder);
    ASSERT_TRUE(a.ok()) << a.error().message;
    const auto& b = labbra::test::defaultHead().face;
    ASSERT_EQ(a->mesh.positions.size(), b.mesh.positions.size());
    EXPECT_EQ(0, std::memcmp(a->mesh.positions.data(), b.mesh.positions.data(), b.mesh.positions.size() * sizeof(Vec3)));
    EXPECT_EQ(a->mesh.indices, b.mesh.indices);

    const fs::path copy = fs::temp_directory_path() / "labbra_scanned_head_test";
    fs::remove_all(copy);
    fs::copy(kData, copy, fs::copy_options::recursive);
    {
        std::fstream f(copy / "neutral.bin", std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(100);
        f.put('\x5a');
    }
    fromFolder.dataDirectory = copy.string();
    auto damaged = labbra::makeScannedHead(fromFolder);
    ASSERT_FALSE(damaged.ok());
    EXPECT_NE(damaged.error().message.find("neutral.bin"), std::string::npos) << damaged.error().message;
    EXPECT_NE(damaged.error().message.find("SHA-256"), std::string::npos) << damaged.error().message;
    fs::remove_all(copy);
}

TEST(PackedMesh, RoundTripsAndRefusesTruncatedOrInconsistentBytesWithTheFileName) {
    labbra::PackedMesh mesh;
    mesh.positions = {{{0, 0, 0}}, {{100, 0, 0}}, {{0, 100, 0}}, {{100, 100, 5}}};
    mesh.uvs = {{{0, 0}}, {{8192, 0}}, {{0, 8192}}, {{8192, 8192}}};
    mesh.polygonSizes = {4};
    mesh.polygonCorners = {0, 1, 3, 2};
    const std::string bytes = labbra::encodePackedMesh(mesh);
    auto back = labbra::decodePackedMesh(bytes, "m.bin");
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(back->polygonCorners, mesh.polygonCorners);
    EXPECT_FLOAT_EQ(back->positionMm(3).z, 0.05f);
    for (size_t cut : {size_t(3), size_t(20), bytes.size() - 1}) {
        auto bad = labbra::decodePackedMesh(bytes.substr(0, cut), "m.bin");
        ASSERT_FALSE(bad.ok()) << cut;
        EXPECT_EQ(bad.error().message.rfind("m.bin: ", 0), 0u) << bad.error().message;
    }
    std::string outOfRange = bytes;
    outOfRange[outOfRange.size() - 1] = '\x7f';  // the last corner names vertex 0x7f02
    EXPECT_FALSE(labbra::decodePackedMesh(outOfRange, "m.bin").ok());

    labbra::PackedShape shape;
    shape.baseVertexCount = 4;
    shape.vertices = {1, 3};
    shape.deltas = {{{10, 0, 0}}, {{0, -20, 0}}};
    const std::string shapeBytes = labbra::encodePackedShape(shape);
    auto s = labbra::decodePackedShape(shapeBytes, "s.bin", 4);
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_FLOAT_EQ(labbra::shapeDisplacementsMm(*s)[3].y, -0.2f);
    EXPECT_FALSE(labbra::decodePackedShape(shapeBytes, "s.bin", 5).ok());  // made for another mesh
    shape.vertices = {3, 1};                                               // not increasing
    EXPECT_FALSE(labbra::decodePackedShape(labbra::encodePackedShape(shape), "s.bin", 4).ok());
}

// The rig's fits agree with the independent check in the kit's notes (rigid lower teeth in
// jawOpen: 25.3 degrees about x through (y, z) = (-5.5, 18.2) mm, 0.10 mm RMS; scleras: centres
// (+-31.2, 36.0, 79.8) mm, radius 15.8 mm).
TEST(ScannedHeadRig, TheJawAndEyeballFitsAgreeWithTheKitsOwnNumbers) {
    labbra::ScannedHeadSummary summary;
    auto face = labbra::makeScannedHead({}, &summary);
    ASSERT_TRUE(face.ok()) << face.error().message;
    const labbra::AutoRigSummary& rig = summary.rig;
    ASSERT_TRUE(rig.jawFitted);
    EXPECT_NEAR(rig.jawAngleDeg, 25.3f, 0.15f);
    EXPECT_LT(rig.jawAxisOffXDeg, 1.f);
    EXPECT_NEAR(rig.jawPivotMm.y, -5.5f, 0.2f);
    EXPECT_NEAR(rig.jawPivotMm.z, 18.2f, 0.2f);
    EXPECT_LT(rig.jawFitRmsMm, 0.15f);
    ASSERT_TRUE(rig.eyeballsFitted);
    for (int side = 0; side < 2; ++side) {
        EXPECT_NEAR(std::fabs(rig.eyeballCentreMm[size_t(side)].x), 31.2f, 0.2f);
        EXPECT_NEAR(rig.eyeballCentreMm[size_t(side)].y, 36.0f, 0.2f);
        EXPECT_NEAR(rig.eyeballCentreMm[size_t(side)].z, 79.8f, 0.2f);
        EXPECT_NEAR(rig.eyeballRadiusMm[size_t(side)], 15.8f, 0.2f);
    }
    // All 84 feature points sit on vertices, each chosen from a landmark, by a geometric rule or
    // by a measured proportion: none is missing or borrowed from the template.
    ASSERT_EQ(rig.featurePoints.size(), 84u);
    for (const auto& c : rig.featurePoints) {
        EXPECT_GE(c.vertex, 0) << c.id.toString();
        EXPECT_TRUE(c.how.rfind("landmark", 0) == 0 || c.how.rfind("geometry", 0) == 0 ||
                    c.how.rfind("measured shape", 0) == 0)
            << c.id.toString() << ": " << c.how;
    }
    // The MPEG-4 frame: +x the face's left (3.5 is the left pupil), +z forward, +y up.
    EXPECT_GT(face->featurePoint(labbra::test::fp(3, 5)).x, 0.f);
    EXPECT_GT(face->featurePoint(labbra::test::fp(9, 3)).z, face->featurePoint(labbra::test::fp(3, 5)).z);
    EXPECT_GT(face->featurePoint(labbra::test::fp(4, 3)).y, face->featurePoint(labbra::test::fp(2, 2)).y);
}

// FAPs 43-47 move the tongue alone: the tongue is separated from the gums it shares a part with.
TEST(ScannedHeadRig, TheTongueMovesAloneAndTheJawCarriesWhatJawOpenCarries) {
    const auto& head = labbra::test::defaultHead();
    const auto& face = head.face;
    const auto rest = labbra::test::deformed(head.rig, {});
    const int tongue = face.description.findRegion("tongue");
    for (const char* fap : {"shift_tongue_tip", "raise_tongue_tip", "thrust_tongue_tip", "raise_tongue", "tongue_roll"}) {
        labbra::FapFrame frame;
        ASSERT_TRUE(labbra::parseFapAssignment(std::string(fap) + "=400", frame).ok());
        const auto moved = labbra::test::deformed(head.rig, frame);
        size_t tongueMoved = 0;
        for (size_t v = 0; v < rest.size(); ++v) {
            const float d = distance(rest[v], moved[v]);
            if (face.description.vertexRegion[v] == tongue)
                tongueMoved += d > 0.05f;
            else
                EXPECT_LT(d, 1e-4f) << fap << " moves vertex " << v << " ("
                                    << face.description.regionNames[face.description.vertexRegion[v]] << ")";
        }
        EXPECT_GT(tongueMoved, 50u) << fap;
    }
    // open_jaw: the lower teeth turn as one body, the upper teeth and upper gums stay.
    labbra::FapFrame open;
    ASSERT_TRUE(labbra::parseFapAssignment("open_jaw=600", open).ok());
    const auto jaw = labbra::test::deformed(head.rig, open);
    const int upperTeeth = face.description.findRegion("upper_teeth"), lowerTeeth = face.description.findRegion("lower_teeth");
    float upperMax = 0.f, lowerMin = 1e9f;
    for (size_t v = 0; v < rest.size(); ++v) {
        const float d = distance(rest[v], jaw[v]);
        if (face.description.vertexRegion[v] == upperTeeth) upperMax = std::max(upperMax, d);
        if (face.description.vertexRegion[v] == lowerTeeth) lowerMin = std::min(lowerMin, d);
    }
    EXPECT_LT(upperMax, 1e-4f);
    EXPECT_GT(lowerMin, 1.f);
    const float lowerLip = distance(rest[face.description.featurePointVertex[labbra::test::fp(2, 3).denseIndex()]],
                                    jaw[face.description.featurePointVertex[labbra::test::fp(2, 3).denseIndex()]]);
    const float upperLip = distance(rest[face.description.featurePointVertex[labbra::test::fp(2, 2).denseIndex()]],
                                    jaw[face.description.featurePointVertex[labbra::test::fp(2, 2).denseIndex()]]);
    EXPECT_GT(lowerLip, 8.f);
    EXPECT_LT(upperLip, 0.1f * lowerLip);
}

}  // namespace
