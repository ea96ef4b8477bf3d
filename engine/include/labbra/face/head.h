// The procedural head: an adult face generated deterministically from anthropometric targets
// (docs/procedural_head.md cites each number), with its region map and feature points; the zones
// of influence come from engine/data/default_head/zones.json. It is the region template of the
// automatic rigging (auto_rig.h) and a small, fast test fixture. The default head, the one users
// see, is the scanned ICT head (scanned_head.h); makeDefaultHead returns it.
#pragma once

#include <string>
#include <vector>

#include "labbra/face/face.h"
#include "labbra/util/result.h"

namespace labbra {

// Anthropometric targets of the generated head, in millimetres. Defaults: a young adult man,
// caliper-style values (Farkas NAW, ANSUR II White 18-30), see docs/procedural_head.md.
struct HeadOptions {
    float interpupillaryMm = 64.f;  // IPD
    float intercanthalMm = 33.f;    // en-en
    float fissureLengthMm = 29.f;   // ex-en (surface, slightly below caliper 31)
    float irisDiameterMm = 11.7f;   // white-to-white
    float eyeballRadiusMm = 12.f;
    float mouthWidthMm = 52.f;      // ch-ch
    float upperVermilionMm = 8.f;   // ls-sto
    float lowerVermilionMm = 9.2f;  // sto-li
    float noseWidthMm = 35.f;       // al-al
    // Vertex budget: the lips need >= 64 vertices on each contour.
    int lipContourVertices = 96;  // vertices on the inner (and outer) lip contour loop
    float skinSpacingMm = 5.5f;   // target edge length away from the mouth and eyes

    bool isValid(std::string* why) const;
    friend bool operator==(const HeadOptions&, const HeadOptions&) = default;
};

struct HeadSummary {
    size_t vertexCount = 0;
    size_t triangleCount = 0;
    size_t innerLipContourVertices = 0;
    size_t outerLipContourVertices = 0;
    std::string briefReport() const;  // one line
};

// Geometry and region map only (no zones): what the generator produces.
struct GeneratedHead {
    FaceMesh mesh;
    FaceDescription description;
    HeadSummary summary;
};
Result<GeneratedHead> generateHeadGeometry(const HeadOptions& options = {});

// The procedural head ready to animate: generated geometry plus the zones embedded from
// engine/data/default_head/zones.json, validated, with FAPUs measured.
Result<Face> makeProceduralHead(const HeadOptions& options = {});

// The embedded zones.json text of the procedural head, the template's zones (in its millimetres).
std::string_view proceduralZonesJson();

// The region template of the automatic rigging (auto_rig.h): the procedural head's positions as
// vendored in engine/data/default_head/template.bin, with its committed region map and zones,
// FAPUs measured. Reading it takes milliseconds where generating the head takes half a second
// (every head load rigs); head_test checks that the file still matches the generator.
Result<Face> loadRigTemplate();
// The bytes of template.bin for a head: its positions quantised to 0.01 mm, no polygons (the
// rigging needs none). What `labbra generate-head --template FILE` writes.
std::string encodeRigTemplate(const FaceMesh& mesh);

// The default head: the scanned ICT head, rigged (scanned_head.h).
Result<Face> makeDefaultHead();

// The default head with the zones of `zonesPath` (parsed against its region map, in its
// millimetres) instead of its own when the path is not empty. Errors name the file.
Result<Face> loadDefaultHead(const std::string& zonesPath);
// The same for another of the kit's speakers (ScannedHeadOptions::identity; empty: the default).
Result<Face> loadDefaultHead(const std::string& zonesPath, const std::vector<float>& identity);

}  // namespace labbra
