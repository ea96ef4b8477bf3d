// A face: its neutral mesh, its MPEG-4 feature points and FAPUs, its region map, and the
// per-FAP zones of influence that drive the pseudo-muscular deformation (seed paper, section 3).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/util/vec.h"

#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra {

// A base-colour texture (glTF 2.0, 3.9.2 baseColorTexture) as its file gave it: decoded for the
// raster pass, and its own bytes kept so that an export writes it back unchanged.
struct FaceTexture {
    enum class Wrap : uint8_t { Repeat = 0, ClampToEdge = 1, MirroredRepeat = 2 };
    std::string name;  // the image's name or URI, for messages
    int width = 0, height = 0;
    std::vector<uint8_t> rgba;  // sRGB colour and linear alpha, 8 bits each, the top row first
    std::string mimeType;       // of `encoded`: image/png or image/jpeg
    std::vector<uint8_t> encoded;
    Wrap wrapS = Wrap::Repeat, wrapT = Wrap::Repeat;
    // The wrap modes as FaceMesh::texcoords carries them (0-8), and back.
    static constexpr int kWrapCode(Wrap s, Wrap t) { return int(s) * 3 + int(t); }
};

// FaceMesh::texcoords of a vertex that reads no texture.
inline constexpr Vec4 kNoTexture{0.f, 0.f, -1.f, 0.f};
// The most textures a face draws (the raster pass holds them as the layers of one array).
inline constexpr int kMaxFaceTextures = 16;

// Triangle mesh of the neutral face, in millimetres, in the MPEG-4 face frame
// (+x = the face's own left, +y up, +z forward out of the face).
struct FaceMesh {
    std::vector<Vec3> positions;
    std::vector<Vec4> colors;  // linear RGB albedo, alpha = specular weight 0..1
    // Surface detail resolved per fragment, so edges stay crisp at any vertex density:
    // x = signed distance to the hairline in mm (> 0: hair), y = eyebrow density 0..1,
    // z = nostril metric (< 1 inside an opening), w = fade into the
    // background 0..1 (1: where a scan's bust is cut off).
    std::vector<Vec4> details;
    // What the fragment shader draws (optional; empty: every vertex kSurfaceDefault):
    // x = material (kMaterialOpaque, kMaterialEyelash: strands in a strip, kMaterialHairShell:
    // one layer of a shell of hair, kMaterialEye: pupil, iris and white, kMaterialOpaqueOneSided,
    // kMaterialSkin, kMaterialMouthInside),
    // y, z = pattern
    // coordinates (eyelash strips: along the lid 0..1, root to tip 0..1; hair shells: azimuth
    // and elevation on the skull in radians; eye: mm across the optical axis),
    // w = opaque: signed distance to the vermilion border in mm (> 0: lip), hair: the layer's
    // height 0..1 over the scalp.
    std::vector<Vec4> surface;
    std::vector<uint32_t> indices;  // triangles, counter-clockwise seen from outside
    // Where a vertex reads its base colour (optional; empty: no vertex does): x, y = the texture
    // coordinates (glTF's: u right, v down from the image's top row), z = the index of the
    // texture in `textures` plus FaceTexture::kWrapCode(wrapS, wrapT) / 16 (< 0: none; the
    // same over a triangle, whose first vertex says), w = the alpha the texture must reach for
    // the fragment to be drawn (<= 0: opaque, the texture's alpha unused; glTF alphaMode MASK
    // and BLEND). The albedo of `colors` multiplies the texture's colour.
    std::vector<Vec4> texcoords;
    std::vector<FaceTexture> textures;
    size_t vertexCount() const { return positions.size(); }
    size_t triangleCount() const { return indices.size() / 3; }
};

inline constexpr float kMaterialOpaque = 0.f, kMaterialEyelash = 1.f, kMaterialHairShell = 2.f, kMaterialEye = 3.f;
// Shaded as kMaterialOpaque, but only ever seen from the front: a closed surface (the skin of a
// scan, teeth), whose back faces the raster pass culls. kMaterialOpaque stays two-sided, since
// the inner lips and cavity of a mesh that does not say otherwise may be seen from behind; hair
// shells and the mouth's inside are culled too, eyelash strips and eyes are not.
inline constexpr float kMaterialOpaqueOneSided = 4.f;
// Skin: drawn as kMaterialOpaqueOneSided, with the skin's fine texture on top (face.frag
// skinTexture: mottling, pores, the specular broken up by them), laid in the rest pose's
// coordinates so it stays on the skin as it moves. Across a triangle from skin to another
// opaque material the texture fades out with the interpolated material value.
inline constexpr float kMaterialSkin = 5.f;
// The mouth's inside (its walls, gums, tongue): shaded as kMaterialOpaque, but it takes no cast
// shadow. How deep it lies already darkens it (the head's paint), and in the lips' shadow as well
// the far cheek's inside went black, a hole in a three-quarter view. One-sided, like
// kMaterialOpaqueOneSided: its surfaces face into the cavity, where the camera sees them from.
// (On the scanned head the back faces culled or drawn give the same bits at /a/, /u/, /f/, /p/,
// a smile and the jaw wide open, front, three-quarter and profile; their ten thousand triangles'
// setup cost a tenth of a frame on lavapipe.)
inline constexpr float kMaterialMouthInside = 6.f;
// The solid surfaces (skin, lips, mouth, teeth): not strands, shells or eyes.
inline constexpr bool isOpaqueMaterial(float m) {
    return m == kMaterialOpaque || m == kMaterialOpaqueOneSided || m == kMaterialSkin || m == kMaterialMouthInside;
}
inline constexpr Vec4 kSurfaceDefault{kMaterialOpaque, 0.f, 0.f, -100.f};

// What the face description says about the mesh: named regions (seed paper figure 1), the vertex
// of each feature point, and named pivots (eyeball centres, jaw hinge).
struct FaceDescription {
    std::vector<std::string> regionNames;
    std::vector<uint16_t> vertexRegion;                          // per vertex, index into regionNames
    std::array<int32_t, kFeaturePointCount> featurePointVertex;  // -1 where the face lacks it
    std::map<std::string, Vec3, std::less<>> pivots;
    FaceDescription() { featurePointVertex.fill(-1); }

    int findRegion(std::string_view name) const;  // -1 when absent
};

// An ellipsoidal zone of influence (seed paper figure 2) around a feature point.
struct Zone {
    FeaturePointId centre;
    Vec3 offsetMm{0.f};  // centre = feature point + offset
    Vec3 radiiMm{10.f};  // semi-axes along x, y, z
    float core = 0.f;    // normalised distance below which the falloff stays 1
    // W_ki of this FAP over each region (by name); regions not listed have weight 0.
    std::vector<std::pair<std::string, float>> regionWeights;
    // Regions moved rigidly: W_j = 1 whatever the distance (teeth, tongue, eyeballs).
    std::vector<std::string> rigidRegions;
    // Tongue roll: the weight is multiplied by |x - centre.x| (a lever arm in mm).
    bool leverX = false;
    // Geodesic distance over which region weights blend at borders; < 0: the zone set's default.
    float blendMm = -1.f;
};

// A bulge or furrow (seed paper equation 2, figures 5-8): the zone's points beyond the A/B
// border plane (area B) move along the outward rest normal by F * K * W1 * W2.
struct Bulge {
    Zone zone;                         // W1: falloff of the ellipsoid; region weights apply too
    Vec3 borderPointOffsetMm{0.f};     // a point of the A/B border, relative to the centre
    Vec3 borderNormal{0.f, 1.f, 0.f};  // points from area A into area B
    float widthMm = 10.f;              // W2 falls back to 0 this far into area B
    float k = 0.f;                     // K_i: bulge height per mm of FAP motion (< 0: furrow)
};

enum class FapMotion : uint8_t {
    Translate,  // equation (1) along the table direction
    Rotate,     // rotation about a pivot, weighted by equation (1)'s W_j * W_ki
    Pupil,      // radial growth of the pupil in the iris plane
};

struct FapRig {
    FapMotion motion = FapMotion::Translate;
    std::string pivot;  // Rotate: a FaceDescription pivot name, or a feature point "7.1"
    // Rotate with a distance unit (jaw, eyelids): past this angle the motion continues as a
    // vertical glide (the jaw: hinge rotation first, then the condyles translate).
    float maxAngleDeg = 90.f;
    std::vector<Zone> zones;
    std::vector<Bulge> bulges;
};

// The per-FAP rig of one face (zones.json). faps[n - 1] describes FAP n; FAPs 1 and 2 stay empty.
struct ZoneSet {
    float blendDistanceMm = 6.f;  // region weights ramp over this geodesic distance at borders
    std::array<std::optional<FapRig>, kFapCount> faps;
};

// A FAP's motion measured on this head, from one of its expression shapes (auto_rig.h): per
// vertex, the displacement in mm for 1 mm of the FAP's own motion at its feature point, along the
// FAP's direction. ISO/IEC 14496-2 defines a FAP's motion at its feature point only; how the rest
// of the face follows is the face model's. Where a head brings the shape, its measured field is
// equation (1)'s W_j * W_ki * direction for the FAP's translation: the falloff and the direction
// per vertex come from the scan (a lower lip retracting rolls in under the upper incisors, as the
// scan's mouthRollLower shows) instead of from an ellipsoid and the table's one direction. For a
// rotating FAP (the jaw, from jawOpen) the field gives each vertex the share of the rotation it
// follows: its motion along the rotation's own, relative to the rigid parts' (the lower teeth),
// in place of W_j * W_ki (deform.cpp, shareOfMeasuredRotation).
struct MeasuredFapMotion {
    int fapNumber = 0;
    std::string shape;        // the shape it was measured from, e.g. "mouthRollLower"
    std::vector<Vec3> perMm;  // one per vertex of the mesh
};

// One of the head's own blendshapes as its file names it (the default head's 53 expression
// shapes, a game avatar's ARKit or viseme targets): the displacement at weight 1, in mm, of the
// vertices it moves. A head driven through them (labbra/bridge/blendshape_drive.h) reaches a
// lip shape by weighting its own targets, as a game engine plays them, instead of through FAPs.
struct MorphTarget {
    std::string name;
    std::vector<uint32_t> vertices;  // ascending, each once
    std::vector<Vec3> deltasMm;      // one per entry of `vertices`
};

struct Face {
    std::string name;
    FaceMesh mesh;
    FaceDescription description;
    ZoneSet zones;
    Fapu fapu;
    std::vector<MeasuredFapMotion> measuredMotions;  // at most one per FAP
    std::vector<MorphTarget> morphTargets;           // at most kMaxMorphTargets; names unique

    Vec3 featurePoint(FeaturePointId id) const;  // neutral position; asserts presence
    bool hasFeaturePoint(FeaturePointId id) const;
    bool implementsFap(int number) const;  // the zone set drives this FAP
};

// Where a face stands and how big it is, for framing it (ISO/IEC 14496-2 gives a face units but
// no place): the similarity, a uniform scale then a translation, that takes the default head's
// frame onto this face's. A camera set up for the default head (RenderOptions: view, zoom,
// look-at) frames any face the same way through it, a head standing 1.6 m up in a full-body
// file as much as the default head itself. The frame's origin is the midpoint of the pupils (3.5,
// 3.6) and its size the face's height from the eyes to the mouth (ENS0 + MNS0, FAPU table), both
// measured once on the default head (kDefaultFrameOriginMm, kDefaultFrameSizeMm). A face within
// 0.5 mm and 0.1 % of them is framed as the default head exactly, so those renders stay bit for bit.
struct FaceFraming {
    float scale = 1.f;
    Vec3 offsetMm{0.f};
    Vec3 apply(Vec3 p) const { return p * scale + offsetMm; }
    bool isIdentity() const { return scale == 1.f && offsetMm.x == 0.f && offsetMm.y == 0.f && offsetMm.z == 0.f; }
};
inline constexpr Vec3 kDefaultFrameOriginMm{0.f, 36.17f, 94.75f};
inline constexpr float kDefaultFrameSizeMm = 69.80635f;
// The identity for a face without pupils or FAPU (nothing to measure by).
FaceFraming framingOf(const Face& face);

// FAPUs measured on the neutral face's feature points (ISO/IEC 14496-2 FAPU table).
Result<Fapu> measureFapu(const FaceMesh& mesh, const FaceDescription& description);

// Parsers of the face data files. `sourceName` names the file in error messages.
Result<FaceDescription> parseFaceDescription(std::string_view json, std::string_view sourceName, size_t vertexCount);
Result<ZoneSet> parseZoneSet(std::string_view json, std::string_view sourceName, const FaceDescription& description);
std::string writeFaceDescription(const FaceDescription& description);
// The zones as zones.json (parseZoneSet reads back the same values, bit for bit).
std::string writeZoneSet(const ZoneSet& zones, std::string_view faceName);

// Loop-free midpoint subdivision (each triangle into four), `levels` times: a denser version of a
// face with the same feature points (original vertices keep their indices), regions, zones and
// FAPUs. Used by the benchmarks (~60k, ~250k, ~1M vertices from the default head).
Result<Face> subdivideFace(const Face& face, int levels);

// The 68 FAPs as `labbra faps` lists them: unit, direction, feature point, quantiser step and
// whether this face implements each; a text table, or a JSON array of objects.
std::string fapListing(const Face& face);
std::string fapListingJson(const Face& face);

// Checks that zones, regions and pivots are consistent with the mesh.
Status validateFace(const Face& face);

}  // namespace labbra
