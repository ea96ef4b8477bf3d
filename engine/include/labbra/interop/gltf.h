// A face and its animation as glTF 2.0 (binary .glb) for Blender, three.js and game engines.
//
// The FAP deformation is linear in each translational FAP (seed paper equation 1; the bulges of
// equation 2 too), so each FAP the animation uses becomes one morph target: the displacement at a
// reference value U, weight = value / U. Rotational FAPs (jaw, eyelids, eyeballs, head) are not
// linear; each gets three targets, the first- to third-order terms of its motion (weights v/U,
// (v/U)^2, (v/U)^3) through samples at U, U/2 and -U (U/4 for one-sided FAPs), and where a
// rotation carries what another FAP displaced (the jaw the lower lip, the head everything) the
// pair's bilinear term is a target too (weight (v1/U1)(v2/U2)). Sampling the exported morph
// animation at the frame times reproduces the engine's vertices within the error the summary
// reports (measured on the frames).
#pragma once

#include <string>
#include <vector>

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/gpu/render.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/speech/articulation.h"
#include "labbra/speech/speech.h"
#include "labbra/util/result.h"

namespace labbra {

struct GltfExportOptions {
    std::string output;             // .glb, written atomically
    std::string descriptionOutput;  // optional: the face description (regions.json format) beside it
    double fps = 25.0;
    std::vector<FapFrame> frames;  // frame i at i / fps; empty: the neutral face, no animation
    std::string name = "labbra face";
    bool isValid(std::string* why) const;
};

struct GltfExportSummary {
    int morphTargets = 0;
    int frames = 0;
    int vertices = 0;
    size_t bytes = 0;
    // The largest distance between the morph animation and the engine's deformation over all
    // frames and vertices (mm), and the FAP where the second-order fit is worst.
    double maxErrorMm = 0;
    std::vector<std::string> targetNames;
};

Result<GltfExportSummary> exportGltf(const Face& face, const DeformRig& rig, const GltfExportOptions& options);

// ---- a game avatar's own asset, animated ----

// A head loaded from a glTF asset (loadGltfFace) and driven through its own blendshapes: the
// asset as it came (its nodes, skins, body, materials and textures byte for byte) plus one
// animation with a `weights` channel on every node whose mesh has targets the frames move (head,
// teeth, beard... matched by name), so it plays in three.js, Blender or a game engine as its
// artist made it. Written as .glb, atomically.
struct AssetAnimationOptions {
    std::string sourcePath;  // the asset the face was loaded from (.glb or .gltf)
    std::string output;      // .glb
    double fps = 25.0;
    std::vector<FapFrame> frames;  // their morph weights (Face::morphTargets order); frame i at i / fps
    std::string name = "labbra speech";
    bool isValid(std::string* why) const;
};
struct AssetAnimationSummary {
    std::vector<std::string> animatedNodes;  // with the number of targets each channel weights
    int frames = 0;
    size_t bytes = 0;
};
Result<AssetAnimationSummary> exportAssetAnimation(const Face& face, const AssetAnimationOptions& options);

// ---- a web player ----

// A self-contained static folder that plays the animation in any browser with WebGL, from any
// static file server, with no network at run time: index.html and player.js (engine/web/), the
// face as face.glb (exportGltf), the voice as speech.wav, the articulatory tracks and phones as
// tracks.json, the camera, lights and backdrop of `render` as labbra.json, and three.js (the npm
// package, pinned in engine/web/package.json) under lib/three/. The page draws the face with the
// engine's own lighting equations and camera, so it matches the engine's render of a frame; the
// audio clock drives the morph weights; play/pause, a scrubber, 0.25x-1x with the pitch kept,
// front and profile cameras, phone captions and a live LH/LW/UP/LP plot. window.labbra.show(t,
// view) draws one instant (for tests and embedding pages).
struct WebPlayerOptions {
    std::string directory;
    double fps = 25.0;
    std::vector<FapFrame> frames;                 // frame i at i / fps (at least one)
    Audio audio;                                  // empty: silence as long as the animation
    std::vector<PhoneSegment> phones;             // optional, for the captions
    std::vector<ArticulatoryState> articulation;  // per frame; empty: measured on the deformed face
    RenderOptions render;                         // size, camera (zoom, look-at), lights, backdrop
    std::string threeDirectory;                   // the npm package "three"; empty: the one installed at build time
    bool isValid(std::string* why) const;
};

struct WebPlayerSummary {
    GltfExportSummary gltf;
    double durationS = 0;
    std::vector<std::string> written;
};

Result<WebPlayerSummary> exportWebPlayer(const Face& face, const DeformRig& rig, const WebPlayerOptions& options);

// ---- faces in ----

struct GltfFaceOptions {
    std::string gltfPath;  // .glb or .gltf
    // The meshes that make the face, by node or mesh name, merged in this order (the
    // description's vertex indices count through them so). Empty: the file's only mesh; else
    // the meshes whose names say they are a head's parts (head, teeth, tongue, eyes, hair,
    // beard, brows, lashes; not body, outfit, hands...); else the first. The summary says which.
    std::vector<std::string> meshes;
    std::string descriptionPath;  // the face description (the format of regions.json): feature
                                  // points as vertex indices, the region of each vertex, pivots;
                                  // or feature points only (indices or [x, y, z] in mm): the rest
                                  // is derived (see loadGltfFace). Empty: the feature points are
                                  // placed from the head's own ARKit shapes (jawOpen, eyeBlink*,
                                  // mouthSmile*, mouthUpperUp*, mouthLowerDown*), else an error.
    std::string zonesPath;        // optional zones.json; default: the default head's zones
    size_t maxVertices = 4'000'000;
    bool isValid(std::string* why) const;
};

// Loads a face: positions from POSITION where the scene puts them (node transforms with their
// parents; a skinned mesh in its bind pose), in mm (labbra's own files keep millimetres under a
// 0.001 scale, so they load bit for bit), COLOR_0 and _DETAILS when present; every primitive of
// every chosen mesh. Errors name the file and the mesh: a missing or non-triangle mesh, a mesh
// name the file lacks (listing those it has), indices out of range, degenerate triangles, a
// transform that is not finite, too many vertices, a description that does not fit the mesh,
// zones naming regions the description lacks. Normals are the engine's.
//
// A description with feature points only ({"format": "labbra-face-description", "version": 1,
// "feature_points": {"2.1": 1234, "8.1": [0, -48, 96], ...}}; positions snap to the nearest
// vertex) gets the rest from the default head: a thin-plate-spline warp fitted on the shared
// feature points carries each vertex into the default head, where the nearest vertex gives its
// region; the pivots (eyeballs, jaw hinge, head) are warped the other way; the default zones are
// scaled by the ratio of the two faces' FAPUs. `summary` says what was derived.
struct GltfFaceSummary {
    std::vector<std::string> derived;  // one line per derived part of the face
};
Result<Face> loadGltfFace(const GltfFaceOptions& options, GltfFaceSummary* summary = nullptr);
// What the rig of a face is, for a user to check their own head (`labbra rig`): what loading
// derived, the vertices of each region, the pivots, the FAPU, the framing, and what a jaw
// opening does to the lips, with warnings where the rig would not work (no lip regions, lips
// that open_jaw leaves together, missing pivots).
struct RigReport {
    std::string name;
    size_t vertices = 0, triangles = 0;
    int featurePoints = 0;  // of the 84
    std::vector<std::string> derived;
    std::vector<std::pair<std::string, size_t>> regionVertices;  // in the description's order
    std::vector<std::pair<std::string, Vec3>> pivots;
    Fapu fapu;
    FaceFraming framing;
    float jawOpeningLipsMm = 0;  // the lips' opening (LH) with open_jaw at 500 MNS, from rest
    std::vector<std::string> warnings;
    std::string text() const;
    std::string json() const;
};
Result<RigReport> describeRig(const Face& face, const GltfFaceSummary& summary);

// The rig as pictures (`labbra rig --sheet`): a row per view (front, profile) and the panels
// side by side: the regions in colour; the face with its feature points (green dots) and pivots
// (red crosses); then, per FAP asked for, how far each vertex moves at a typical value of it (a
// heat map over grey: its zone, region weights and falloff at once). Titled panels, a legend.
struct RigSheetOptions {
    int panelSize = 384;                     // pixels, square
    std::vector<int> faps = {3, 5, 19, 53};  // open_jaw, raise_b_midlip, close_t_l_eyelid, stretch_l_cornerlip
    bool validation = false;
    bool isValid(std::string* why) const;
};
Result<Image> drawRigSheet(const Face& face, const RigSheetOptions& options = {});

// A face's measured FAP motions (face.h, MeasuredFapMotion) as the description carries them:
// labbra's own export writes them, so a face exported and loaded again keeps the lips' measured
// roll. {"measured_motions": [{"fap": 16, "shape": "mouthRollLower", "vertices": [ascending
// indices], "mm_per_mm": [x, y, z per vertex]}]}; vertices not listed
// have none. Absent: none. Errors name the file and the entry (fuzzed).
Result<std::vector<MeasuredFapMotion>> parseMeasuredMotions(std::string_view descriptionJson,
                                                            std::string_view sourceName, size_t vertexCount);

// The mesh part of loadGltfFace from the bytes of a .glb, and its morph targets merged by name
// when `morphTargets` is given (fuzzed).
Result<FaceMesh> parseGlbFaceMesh(std::string_view bytes, std::string_view sourceName, size_t maxVertices = 4'000'000,
                                  std::vector<MorphTarget>* morphTargets = nullptr);

}  // namespace labbra
