// How well do FAPs reproduce real expressions? For each of the scanned head's expression shapes
// (the kit's ARKit-named light-stage scans, at weight 1), the bounded FAP values whose
// pseudo-muscular deformation (seed paper equations 1 and 2, on the engine's own rig) comes
// closest to the scan, found by bounded least squares (Ceres, Levenberg-Marquardt), and the
// distance that is left, in mm, over the lips and over the whole face (docs/expressions.md).
#pragma once

#include <string>
#include <vector>

#include "labbra/util/result.h"
#include "labbra/util/vec.h"

namespace labbra::fit {

// The shapes scored by default, in the report's order. "jawOpen+mouthClose" is the sum of the
// two scans: mouthClose is a corrective for jawOpen, never scored alone.
std::vector<std::string> defaultExpressionShapes();
// The shapes zones and weights may be tuned on (the _L shapes, jawOpen, mouthFunnel); every
// other is reported as held out.
bool expressionShapeTunable(const std::string& shape);

// One FAP the fit may use, with its bounds in FAP units of the face being fitted.
struct ExpressionFapBound {
    int fap = 0;
    float lower = 0.f, upper = 0.f;
};

struct ExpressionFitOptions {
    std::vector<std::string> shapes = defaultExpressionShapes();
    // The speaker (scanned_head.h): the scans are added to the speaker's neutral face, as the kit
    // does, and the rig is derived on it. Empty: the mean face.
    std::vector<float> identity;
    std::string dataDirectory;  // the vendored head's folder; empty: the embedded one
    // A zones file (zones.json format, in the head's mm) to score instead of the rig's own zones:
    // how a speech scientist tries a change to them against the scans. Empty: the rig's.
    std::string zonesPath;
    // The lip region's vertex set (lip_region.json format); empty: the committed one.
    std::string lipRegionPath;
    // The fit's weight on a face vertex outside the lip region, against 1 inside it.
    float faceWeight = 0.3f;
    int maxIterations = 60;
    int threads = 1;
    bool isValid(std::string* why) const;
};

struct ExpressionFitResult {
    std::string shape;
    bool heldOut = false;
    std::vector<ExpressionFapBound> bounds;  // the FAP subset and its bounds
    std::vector<float> faps;                 // the fitted values, one per bound
    float lipRmsMm = 0.f, lipMaxMm = 0.f;    // distance from the scan, over the lip region
    float faceRmsMm = 0.f, faceMaxMm = 0.f;  // over the face region
    float scanLipRmsMm = 0.f;                // how far the scan itself moves the lip region
    float scanFaceRmsMm = 0.f;
    int iterations = 0;       // over every start
    int starts = 1;           // the fit's starting points; the best end is kept
    std::string termination;  // Ceres's word for why the kept one stopped
    // Over every vertex of the head (0 outside the face region): the scan's displacement and the
    // fit's remaining distance from it, for figures.
    std::vector<Vec3> scanDisplacementMm;
    std::vector<float> errorMm;
};

struct ExpressionReport {
    std::string face;  // "ict_head", with the identity
    size_t lipRegionVertices = 0, faceRegionVertices = 0;
    float faceWeight = 0.f;
    std::vector<ExpressionFitResult> shapes;
    // The shapes with a target (lip RMS <= 1 mm) and whether they meet it.
    std::string briefReport() const;
    std::string json() const;  // {"shapes": {NAME: {lip_rms_mm, ..., faps, held_out}}, ...}
};

// The lip region (docs/expressions.md): the face skin within 15 mm, along the mesh's edges, of
// the lip landmarks 48-67, and the inner lips (the rig's upper_lip and lower_lip regions beyond the
// face part). Sorted vertex indices of the vendored head; the same for every speaker, since
// identities keep the vertex order. The committed set is this function's output on the mean face.
Result<std::vector<uint32_t>> deriveLipRegion(const std::string& dataDirectory = {});
std::string writeLipRegion(const std::vector<uint32_t>& vertices);
Result<std::vector<uint32_t>> parseLipRegion(std::string_view text, std::string_view sourceName, size_t vertexCount);

Result<ExpressionReport> evaluateExpressions(const ExpressionFitOptions& options);

struct ExpressionOutputs {
    std::string directory;   // figures (one PNG a shape: scan, FAP fit, error) and the report
    std::string reportPath;  // empty: DIRECTORY/report.json, or none when there is no directory
    int figureSize = 384;    // pixels of each of a figure's three panels
    bool validation = false;
};
// Writes the report and figures atomically; returns the paths written.
Result<std::vector<std::string>> writeExpressionReport(const ExpressionReport& report, const ExpressionFitOptions& fit,
                                                       const ExpressionOutputs& outputs);

}  // namespace labbra::fit
