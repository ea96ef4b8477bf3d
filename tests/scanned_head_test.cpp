// The vendored ICT head: its files against the converter's checksums, the packed-file decoders,
// and the automatic rigging measured against the kit's own shapes (docs/default_head.md).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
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

float distance(Vec3 a, Vec3 b) {
    return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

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
    for (const auto& [name, shape] : manifest["shapes"].items())
        EXPECT_TRUE(listed.count(shape["file"].get<std::string>())) << name;
    for (const auto& entry : fs::recursive_directory_iterator(kData)) {
        if (!entry.is_regular_file()) continue;
        const std::string rel = fs::relative(entry.path(), kData).string();
        if (rel == "manifest.json" || rel == "LICENSE") continue;
        EXPECT_TRUE(listed.count(rel)) << rel << " is not in the manifest";
    }
    // Every identity mode is listed too.
    for (const auto& mode : manifest["identity_modes"])
        EXPECT_TRUE(listed.count(mode["file"].get<std::string>())) << mode["file"];
    EXPECT_EQ(manifest["identity_modes"].size(), 100u);
    // The vendored head stays compact: the real-head and identities issues' budget is 12 MB.
    EXPECT_LT(bytes, size_t(10) << 20);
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
    EXPECT_EQ(0,
              std::memcmp(a->mesh.positions.data(), b.mesh.positions.data(), b.mesh.positions.size() * sizeof(Vec3)));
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

// The upper lashes leave the lid rising and curl up along their length (curlUpperLashes): the
// kit's hung 5.6 mm down over the outer third, dark stripes across the white in profile.
TEST(ScannedHeadLook, TheUpperLashesRiseFromTheLidAndCurlUp) {
    const labbra::Face& face = labbra::test::defaultHead().face;
    const auto& m = face.mesh;
    // Per eye and per tenth along the lid: the mean root, middle and tip of the upper strips.
    struct Sums {
        Vec3 root{0.f}, middle{0.f}, tip{0.f};
        float roots = 0.f, middles = 0.f, tips = 0.f;
    };
    std::map<std::pair<bool, int>, Sums> bins;
    for (size_t v = 0; v < m.vertexCount(); ++v) {
        const labbra::Vec4 s = m.surface[v];
        if (s.x != labbra::kMaterialEyelash || s.w < 0.75f) continue;  // the lower row is shorter
        Sums& b = bins[{m.positions[v].x > 0.f, std::min(int(s.y * 10.f), 9)}];
        auto add = [&](Vec3& sum, float& count) { sum += m.positions[v], count += 1.f; };
        if (s.z < 0.15f) add(b.root, b.roots);
        if (std::fabs(s.z - 0.5f) < 0.15f) add(b.middle, b.middles);
        if (s.z > 0.85f) add(b.tip, b.tips);
    }
    ASSERT_EQ(bins.size(), 20u);
    for (const auto& [key, b] : bins) {
        SCOPED_TRACE((key.first ? "left, " : "right, ") + std::to_string(key.second) + "/10 along the lid");
        ASSERT_GT(b.roots * b.middles * b.tips, 0.f);
        const Vec3 root = b.root / b.roots, middle = b.middle / b.middles, tip = b.tip / b.tips;
        const float length = distance(root, tip);
        EXPECT_GT(length, 5.f);
        // Rising by at least 17 degrees root to tip, and curling up, concave towards the brow:
        // leaving the lid low and turning up, the middle lies under the chord.
        EXPECT_GT(tip.y - root.y, 0.3f * length);
        EXPECT_LT(middle.y - 0.5f * (root.y + tip.y), -0.3f);
    }
}

// Each eye's inner corner shows its caruncle (paint): a pink, moist mound between the white and
// the lids' skin, redder and glossier than the upper lid's skin 3.5 to 5 mm from the corner.
TEST(ScannedHeadLook, TheInnerCornersShowTheCaruncle) {
    const labbra::Face& face = labbra::test::defaultHead().face;
    const auto& m = face.mesh;
    for (auto [inner, inward] : {std::pair{labbra::test::fp(3, 11), 1.5f}, {labbra::test::fp(3, 8), -1.5f}}) {
        SCOPED_TRACE(inner.toString());
        const Vec3 canthus = face.featurePoint(inner);
        const Vec3 centre = canthus + Vec3{inward, 0.f, -0.5f};
        float caruncleRedness = 0.f, lidRedness = 0.f, caruncleGloss = 0.f, lidGloss = 0.f;
        int caruncles = 0, lids = 0;
        for (size_t v = 0; v < m.vertexCount(); ++v) {
            if (m.surface[v].x != labbra::kMaterialSkin) continue;
            const labbra::Vec4 c = m.colors[v];
            const Vec3 p = m.positions[v];
            if (distance(p, centre) < 1.f && canthus.z - p.z > 0.4f) {
                caruncleRedness += c.x / c.y, caruncleGloss += c.w, ++caruncles;
            } else if (const float d = distance(p, canthus); d > 3.5f && d < 5.f && p.y > canthus.y + 3.f) {
                lidRedness += c.x / c.y, lidGloss += c.w, ++lids;
            }
        }
        ASSERT_GT(caruncles, 0);
        ASSERT_GT(lids, 0);
        std::printf("%s: red/green %.2f (the lid above %.2f), gloss %.2f (%.2f)\n", inner.toString().c_str(),
                    caruncleRedness / float(caruncles), lidRedness / float(lids), caruncleGloss / float(caruncles),
                    lidGloss / float(lids));
        EXPECT_GT(caruncleRedness / float(caruncles), lidRedness / float(lids) + 0.2f);
        EXPECT_GT(caruncleGloss / float(caruncles), lidGloss / float(lids) + 0.15f);
    }
}

// FAPs 43-47 move the tongue alone: the tongue is separated from the gums it shares a part with.
TEST(ScannedHeadRig, TheTongueMovesAloneAndTheJawCarriesWhatJawOpenCarries) {
    const auto& head = labbra::test::defaultHead();
    const auto& face = head.face;
    const auto rest = labbra::test::deformed(head.rig, {});
    const int tongue = face.description.findRegion("tongue");
    for (const char* fap :
         {"shift_tongue_tip", "raise_tongue_tip", "thrust_tongue_tip", "raise_tongue", "tongue_roll"}) {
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
    const int upperTeeth = face.description.findRegion("upper_teeth"),
              lowerTeeth = face.description.findRegion("lower_teeth");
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
    // Each gum goes with its own teeth: in front of the molars no triangle joins an upper gum to
    // a lower one and stretches as the jaw opens (the upper incisors overlap the lower ones, and
    // the lower gum's labial side was once given to the upper teeth: a pink strip in the mouth).
    const float incisorZ = rest[size_t(face.description.featurePointVertex[labbra::test::fp(9, 10).denseIndex()])].z;
    const auto& m = face.mesh;
    size_t stretched = 0;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        bool upper = false, lower = false;
        float z = 0.f, worst = 0.f;
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = m.indices[t + size_t(k)], b = m.indices[t + size_t((k + 1) % 3)];
            upper |= face.description.vertexRegion[a] == upperTeeth;
            lower |= face.description.vertexRegion[a] == lowerTeeth;
            z += rest[a].z / 3.f;
            const float r = distance(rest[a], rest[b]);
            if (r > 1e-3f) worst = std::max(worst, distance(jaw[a], jaw[b]) / r);
        }
        if (upper && lower && z > incisorZ - 40.f && worst > 3.f) ++stretched;
    }
    EXPECT_EQ(stretched, 0u) << "gum triangles between the upper and lower teeth stretch as the jaw opens";
}

}  // namespace

// ---- contact, not penetration ----

#include "labbra/bridge/articulation_faps.h"
#include "labbra/speech/articulation.h"

namespace {

std::vector<Vec3> vertexNormals(const labbra::FaceMesh& m, const std::vector<Vec3>& positions) {
    std::vector<Vec3> n(positions.size(), Vec3{0.f});
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        const Vec3 a = positions[m.indices[t]], b = positions[m.indices[t + 1]], c = positions[m.indices[t + 2]];
        const Vec3 e1 = b - a, e2 = c - a;
        const Vec3 cr{e1.y * e2.z - e1.z * e2.y, e1.z * e2.x - e1.x * e2.z, e1.x * e2.y - e1.y * e2.x};
        for (int k = 0; k < 3; ++k) n[m.indices[t + k]] = n[m.indices[t + k]] + cr;
    }
    for (Vec3& v : n) {
        const float l = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
        if (l > 0) v = (1.f / l) * v;
    }
    return n;
}

// How deep the lips go into the teeth (mm, > 0: inside): each lip vertex against the nearest
// tooth vertex and its outward normal, for lip vertices within 3 mm of a tooth.
std::vector<float> lipsIntoTeeth(const labbra::Face& face, const std::vector<Vec3>& p,
                                 const std::vector<Vec3>& normals) {
    const auto& d = face.description;
    const int ul = d.findRegion("upper_lip"), ll = d.findRegion("lower_lip");
    const int ut = d.findRegion("upper_teeth"), lt = d.findRegion("lower_teeth");
    std::vector<size_t> teeth;
    // The teeth themselves (not the gums that share their regions): white, as painted.
    for (size_t v = 0; v < p.size(); ++v)
        if ((d.vertexRegion[v] == ut || d.vertexRegion[v] == lt) && face.mesh.colors[v].x > 0.5f) teeth.push_back(v);
    std::vector<float> depth(p.size(), -1e9f);
    for (size_t v = 0; v < p.size(); ++v) {
        if (d.vertexRegion[v] != ul && d.vertexRegion[v] != ll) continue;
        float best = 3.f;
        size_t nearest = SIZE_MAX;
        for (size_t t : teeth) {
            const float e = distance(p[v], p[t]);
            if (e < best) {
                best = e;
                nearest = t;
            }
        }
        if (nearest == SIZE_MAX) continue;
        const Vec3 r = p[v] - p[nearest];
        depth[v] = -(r.x * normals[nearest].x + r.y * normals[nearest].y + r.z * normals[nearest].z);
    }
    return depth;
}

// The deepest a vertex goes in at `now` among those clearly outside at rest (the scan tucks some
// lid and lip tissue behind the eye and the teeth already; that is not penetration).
float newPenetration(const std::vector<float>& rest, const std::vector<float>& now, size_t* where = nullptr) {
    float worst = -1e9f;
    for (size_t v = 0; v < rest.size(); ++v)
        if (rest[v] > -1e8f && rest[v] < -0.2f && now[v] > worst) {
            worst = now[v];
            if (where) *where = v;
        }
    return worst;
}

// How far the upper lid goes inside the eye's outer surface, cornea included (mm, > 0: the cornea
// pokes through): each lid vertex against the radius of the sclera shell, cornea triangles
// included (they are not drawn, but they are where the cornea is), along the ray from the centre.
std::vector<float> corneaThroughLid(const labbra::Face& face, const std::vector<Vec3>& p, bool left, bool upper,
                                    const std::vector<std::array<uint32_t, 3>>& shell) {
    const auto& d = face.description;
    const int lid = d.findRegion(upper ? (left ? "upper_eyelid_l" : "upper_eyelid_r")
                                       : (left ? "lower_eyelid_l" : "lower_eyelid_r"));
    const Vec3 c = d.pivots.at(left ? "eyeball_l" : "eyeball_r");
    std::vector<float> depth(p.size(), -1e9f);
    // Only what is drawn: the lacrimal fluid and the eye blend share the lid's region but are
    // culled (no triangle), so they cannot be seen poking through anything.
    std::vector<char> drawn(p.size(), 0);
    for (uint32_t i : face.mesh.indices) drawn[i] = 1;
    for (size_t v = 0; v < p.size(); ++v) {
        const float material = face.mesh.surface[v].x;
        const bool skin = labbra::isOpaqueMaterial(material);
        if (d.vertexRegion[v] != lid || !skin || !drawn[v]) continue;
        const Vec3 r = p[v] - c;
        const float l = std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z);
        if (r.z < 0.f || l > 22.f) continue;  // the front of the eye only
        const Vec3 dir = (1.f / l) * r;
        // Moller-Trumbore, the ray from the centre along dir.
        for (const auto& t : shell) {
            const Vec3 a = p[t[0]] - c, e1 = p[t[1]] - p[t[0]], e2 = p[t[2]] - p[t[0]];
            const Vec3 h{dir.y * e2.z - dir.z * e2.y, dir.z * e2.x - dir.x * e2.z, dir.x * e2.y - dir.y * e2.x};
            const float det = e1.x * h.x + e1.y * h.y + e1.z * h.z;
            if (std::fabs(det) < 1e-9f) continue;
            const Vec3 s{-a.x, -a.y, -a.z};
            const float u = (s.x * h.x + s.y * h.y + s.z * h.z) / det;
            if (u < 0.f || u > 1.f) continue;
            const Vec3 q{s.y * e1.z - s.z * e1.y, s.z * e1.x - s.x * e1.z, s.x * e1.y - s.y * e1.x};
            const float w = (dir.x * q.x + dir.y * q.y + dir.z * q.z) / det;
            if (w < 0.f || u + w > 1.f) continue;
            const float along = (e2.x * q.x + e2.y * q.y + e2.z * q.z) / det;
            if (along > 0.f) depth[v] = std::max(depth[v], along - l);
        }
    }
    return depth;
}

// The outer shell of each eye: the kit's sclera mesh, cornea included, its part's polygons in the
// packed file (the vertex ranges of manifest.json).
std::vector<std::array<uint32_t, 3>> eyeShell(bool left) {
    auto manifest = nlohmann::json::parse(*labbra::readFile(kData + "/manifest.json"));
    uint32_t first = 0, count = 0;
    for (const auto& part : manifest["parts"])
        if (part["name"] == (left ? "sclera_l" : "sclera_r")) {
            first = part["first_vertex"].get<uint32_t>();
            count = part["vertex_count"].get<uint32_t>();
        }
    auto sclera = [&](uint32_t v) { return v >= first && v < first + count; };
    std::vector<std::array<uint32_t, 3>> out;
    auto bytes = labbra::readFile(kData + "/neutral.bin");
    auto packed = labbra::decodePackedMesh(*bytes, "neutral.bin");
    size_t c = 0;
    for (uint8_t size : packed->polygonSizes) {
        const uint16_t* q = &packed->polygonCorners[c];
        c += size;
        if (!sclera(q[0]) || !sclera(q[1]) || !sclera(q[2])) continue;
        out.push_back({q[0], q[1], q[2]});
        if (size == 4) out.push_back({q[0], q[2], q[3]});
    }
    return out;
}

// The lids: no penetration (buildRig keeps them off the eye). The teeth: measured against the
// nearest tooth vertex's tangent plane, as posed (the lower teeth turn with the jaw), so within
// the tooth mesh's spacing; the bound is today's value (docs/default_head.md, "Known limits"), so
// a change that makes it worse fails here. The lips slide on the teeth (buildRig).
// lidBound: how close the eye may come to a lid's inside (mm, < 0: behind it); lipBound: how far
// a lip may go into the teeth (mm).
constexpr float kOtherSpeakersLidBoundMm = 0.25f, kOtherSpeakersLipBoundMm = 1.6f;

void checkContact(const labbra::test::DefaultHead& head, float lidBound, float lipBound) {
    const auto& face = head.face;
    const auto rest = labbra::test::deformed(head.rig, {});
    const auto normals = vertexNormals(face.mesh, rest);
    const auto shellL = eyeShell(true), shellR = eyeShell(false);
    ASSERT_GT(shellL.size(), 500u);
    float lidWorst = -1e9f;
    // The upper lids through a blink (FAPs 19 and 20, IRISD units: 1024 shuts them) and raised as
    // the expressions raise them (to -220); the lower lids closing (21, 22) and pushed up by the
    // cheeks (41, 42), as far as keepLidsOffTheEyes looks (512).
    struct Motion {
        int left, right;
        bool upper;
        std::vector<float> values;
    };
    for (const Motion& m :
         {Motion{19, 20, true, {-256.f, 256.f, 512.f, 768.f, 1024.f}}, Motion{21, 22, false, {128.f, 256.f, 512.f}},
          Motion{41, 42, false, {128.f, 256.f, 512.f}}}) {
        const auto restL = corneaThroughLid(face, rest, true, m.upper, shellL),
                   restR = corneaThroughLid(face, rest, false, m.upper, shellR);
        for (float value : m.values) {
            labbra::FapFrame f;
            f[m.left] = f[m.right] = value;
            const auto p = labbra::test::deformed(head.rig, f);
            size_t whereL = 0, whereR = 0;
            const float left = newPenetration(restL, corneaThroughLid(face, p, true, m.upper, shellL), &whereL);
            const float right = newPenetration(restR, corneaThroughLid(face, p, false, m.upper, shellR), &whereR);
            const float here = std::max(left, right);
            std::printf("  FAPs %d, %d at %.0f: %.2f mm (left %.2f at vertex %zu, right %.2f at vertex %zu)\n", m.left,
                        m.right, value, here, left, whereL, right, whereR);
            lidWorst = std::max(lidWorst, here);
        }
    }
    std::printf("lids: the eye goes %.2f mm into them at worst (< 0: stays behind them)\n", lidWorst);
    // buildRig keeps 0.15 mm between a moving lid and the eye (keepLidsOffTheEyes).
    EXPECT_LT(lidWorst, lidBound) << "the eye comes too near a lid's inside";
    // Speech: every Italian phone's lip target, as speech poses it.
    auto targets = labbra::italianTargets();
    ASSERT_TRUE(targets.ok());
    const auto lipRest = lipsIntoTeeth(face, rest, normals);
    float lipWorst = -1e9f;
    std::string worstPhone;
    for (const auto& t : *targets) {
        auto faps = labbra::articulationToFaps(face, head.rig, t.target);
        ASSERT_TRUE(faps.ok()) << t.phone;
        auto withContact = labbra::withLabiodentalContact(face, head.rig, *faps, labbra::labiodentalWeight(t.target));
        ASSERT_TRUE(withContact.ok());
        const auto p = labbra::test::deformed(head.rig, *withContact);
        size_t where = 0;
        const float depth = newPenetration(lipRest, lipsIntoTeeth(face, p, vertexNormals(face.mesh, p)), &where);
        if (depth > lipWorst) {
            lipWorst = depth;
            worstPhone = t.phone + " at vertex " + std::to_string(where) + " (" +
                         face.description.regionNames[face.description.vertexRegion[where]] + ")";
        }
    }
    std::printf("speech: the lips go %.2f mm into the teeth at worst (%s)\n", lipWorst, worstPhone.c_str());
    EXPECT_LT(lipWorst, lipBound) << worstPhone;
}

TEST(ScannedHeadContact, LidsClearTheCorneaAndTheLipsStayWithinTheMeasuredBound) {
    checkContact(labbra::test::defaultHead(), -0.1f, 0.3f);
}

// The kit's other speakers (the identities keep the vertex order, so the eye shells are the same
// polygons). The default head's bounds are not met there: over 50 speakers the lips go up to
// 1.57 mm into the teeth in speech (median 0.34; 2.03 and 0.73 before the lips' halves slid
// apart), and on 28 of them the eye comes within 0.1 mm of a lid's inside, through it by 0.22 mm
// at worst (benchmarks/results/2026-12-25-identities-session25-2vcpu.md).
// The lips slide on the teeth only where the rig lets them, and other speakers' lips and lids sit
// closer to the teeth and eyes. The bounds here are the worst measured over those 50, so that a
// change making any of them worse fails.
TEST(ScannedHeadContact, AndOnOtherSpeakers) {
    for (uint64_t seed : labbra::test::identitySeeds({2})) {
        SCOPED_TRACE("identity " + std::to_string(seed));
        std::printf("identity %llu:\n", static_cast<unsigned long long>(seed));
        labbra::ScannedHeadOptions options;
        options.identity = labbra::randomIdentity(seed);
        checkContact(labbra::test::riggedOrAbort(labbra::makeScannedHead(options)), kOtherSpeakersLidBoundMm,
                     kOtherSpeakersLipBoundMm);
    }
}

// The jaw carries the skin as far as jawOpen shows (shareOfMeasuredRotation): the chin and the
// lower lip nearly all the way, the mouth's corners a part of it, the upper lip and the nose not.
TEST(ScannedHeadRig, TheJawCarriesTheSkinAsJawOpenShows) {
    const auto& head = labbra::test::defaultHead();
    const auto& face = head.face;
    const auto vertex = [&](int g, int i) {
        return size_t(face.description.featurePointVertex[labbra::test::fp(g, i).denseIndex()]);
    };
    const float mns = face.fapu.unitSize(labbra::FapUnit::MNS);
    labbra::FapFrame open;
    open[3] = 12.f / mns;  // the chin 12 mm down
    const auto p = labbra::test::deformed(head.rig, open);
    const auto& rest = face.mesh.positions;
    const auto down = [&](size_t v) { return rest[v].y - p[v].y; };
    EXPECT_NEAR(down(vertex(2, 1)), 12.f, 0.25f);  // the chin: value x MNS (MPEG-4)
    // The lower lip's midpoint, inner and outer, follows the jaw nearly whole.
    EXPECT_GT(down(vertex(2, 3)), 0.75f * down(vertex(2, 1)));
    EXPECT_GT(down(vertex(8, 2)), 0.75f * down(vertex(2, 1)));
    // The corners part of the way; the upper lip's midpoint and the nose tip stay.
    for (int corner : {3, 4}) {
        EXPECT_GT(down(vertex(8, corner)), 0.1f * down(vertex(2, 1))) << corner;
        EXPECT_LT(down(vertex(8, corner)), 0.7f * down(vertex(2, 1))) << corner;
    }
    EXPECT_LT(std::fabs(down(vertex(8, 1))), 0.12f * down(vertex(2, 1)));
    EXPECT_LT(std::fabs(down(vertex(9, 3))), 0.1f);
}

// The lips' protrusion FAPs take their motion from the scan's mouthRollLower/Upper: retracting,
// a lip rolls in (its outer border moves toward the mouth's line), while its feature point still
// moves along the FAP's direction only (checked for every FAP in deform_test).
TEST(ScannedHeadRig, TheLipsRollInAsTheyRetractAsTheScanShows) {
    const auto& head = labbra::test::defaultHead();
    const auto& face = head.face;
    ASSERT_EQ(face.measuredMotions.size(), 3u);
    for (const auto& m : face.measuredMotions) {
        EXPECT_TRUE(m.fapNumber == 16 || m.fapNumber == 17 || m.fapNumber == 3) << m.fapNumber;
        EXPECT_EQ(m.perMm.size(), face.mesh.vertexCount()) << m.shape;
    }
    const auto vertex = [&](int g, int i) {
        return size_t(face.description.featurePointVertex[labbra::test::fp(g, i).denseIndex()]);
    };
    const auto& rest = face.mesh.positions;
    const float mns = face.fapu.unitSize(labbra::FapUnit::MNS);
    // 5 mm of retraction of each lip.
    labbra::FapFrame lower, upper;
    lower[16] = -5.f / mns;
    upper[17] = -5.f / mns;
    const auto pl = labbra::test::deformed(head.rig, lower), pu = labbra::test::deformed(head.rig, upper);
    const size_t outerLower = vertex(8, 2), innerLower = vertex(2, 3), outerUpper = vertex(8, 1),
                 innerUpper = vertex(2, 2);
    EXPECT_NEAR(pl[innerLower].z - rest[innerLower].z, -5.f, 0.1f);
    EXPECT_NEAR(pu[innerUpper].z - rest[innerUpper].z, -5.f, 0.1f);
    // mouthRollLower: the outer border rises 0.72 mm a millimetre of the inner edge's retraction,
    // mouthRollUpper: the upper one drops 0.5; the zone's falloff takes some of it.
    EXPECT_GT(pl[outerLower].y - rest[outerLower].y, 2.f);
    EXPECT_LT(pu[outerUpper].y - rest[outerUpper].y, -1.5f);
    // Protruding, the same path turns the lower lip out: its outer border drops.
    labbra::FapFrame forward;
    forward[16] = 3.f / mns;
    const auto pf = labbra::test::deformed(head.rig, forward);
    EXPECT_LT(pf[outerLower].y - rest[outerLower].y, -1.f);
}

// /f v/: the lower lip's inner edge under the upper incisal edge, its vermilion turned up under
// the teeth (thinner from the front than at rest); the rounded vowel's upper lip rises less at
// its sides than at its middle, the open /a/ as much.
TEST(ScannedHeadRig, LabiodentalTuckAndRoundedOpening) {
    const auto& head = labbra::test::defaultHead();
    const auto& face = head.face;
    const auto vertex = [&](int g, int i) {
        return size_t(face.description.featurePointVertex[labbra::test::fp(g, i).denseIndex()]);
    };
    const auto& rest = face.mesh.positions;
    auto targets = labbra::italianTargets();
    ASSERT_TRUE(targets.ok());
    auto pose = [&](const char* phone) {
        const auto* t = labbra::findTarget(*targets, phone);
        EXPECT_NE(t, nullptr) << phone;
        auto faps = labbra::articulationToFaps(face, head.rig, t->target);
        EXPECT_TRUE(faps.ok()) << phone;
        auto withContact = labbra::withLabiodentalContact(face, head.rig, *faps, labbra::labiodentalWeight(t->target));
        EXPECT_TRUE(withContact.ok()) << phone;
        return labbra::test::deformed(head.rig, *withContact);
    };
    const size_t outerLower = vertex(8, 2), innerLower = vertex(2, 3), incisor = vertex(9, 10);
    const auto f = pose("f");
    const float mns = face.fapu.unitSize(labbra::FapUnit::MNS) * 1024.f;
    EXPECT_NEAR(f[innerLower].z, f[incisor].z, 0.1f);
    EXPECT_NEAR(f[innerLower].y, f[incisor].y - 0.05f * mns, 0.1f);
    const float restVermilion = rest[innerLower].y - rest[outerLower].y;
    const float fVermilion = f[innerLower].y - f[outerLower].y;
    std::printf("/f/: the lower vermilion shows %.1f mm high (%.1f at rest)\n", fVermilion, restVermilion);
    EXPECT_LT(fVermilion, 0.7f * restVermilion);
    auto sideShare = [&](const char* phone) {
        const auto p = pose(phone);
        const size_t mid = vertex(2, 2), side = vertex(2, 6);
        return (p[side].y - rest[side].y) / (p[mid].y - rest[mid].y);
    };
    const float u = sideShare("u1"), a = sideShare("a1");
    std::printf("the upper lip's side rises %.0f %% of its middle at /u/, %.0f %% at /a/\n", 100 * u, 100 * a);
    EXPECT_LT(u, 0.8f);
    EXPECT_GT(a, 0.95f);
}

// A measured motion that does not cover the mesh, or names a FAP twice, is refused by name.
TEST(ScannedHeadRig, AMeasuredMotionMustCoverTheMeshOnce) {
    labbra::Face face = labbra::test::defaultHead().face;
    face.measuredMotions.front().perMm.pop_back();
    auto st = labbra::validateFace(face);
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.error().message.find("mouthRollLower"), std::string::npos) << st.error().message;
    face = labbra::test::defaultHead().face;
    face.measuredMotions.push_back(face.measuredMotions.front());
    st = labbra::validateFace(face);
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.error().message.find("two measured motions"), std::string::npos) << st.error().message;
    // Subdivision keeps them over the new vertices.
    auto dense = labbra::subdivideFace(labbra::test::defaultHead().face, 1);
    ASSERT_TRUE(dense.ok());
    for (const auto& m : dense->measuredMotions) EXPECT_EQ(m.perMm.size(), dense->mesh.vertexCount());
    EXPECT_TRUE(labbra::validateFace(*dense).ok());
}

}  // namespace
