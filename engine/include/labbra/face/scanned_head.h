// The default head: the ICT-FaceKit Light neutral face (a light-stage scan, MIT licence,
// engine/data/ict_head/LICENSE), vendored as compact binary files (docs/ict_head.md) embedded in
// the library, rigged by the automatic rigging every head goes through (auto_rig.h), and
// painted with a procedural skin, lips, eyes, teeth and hair (docs/default_head.md).
#pragma once

#include <string>
#include <vector>

#include "labbra/face/auto_rig.h"
#include "labbra/face/face.h"
#include "labbra/util/result.h"

namespace labbra {

struct ScannedHeadOptions {
    // A folder written by labbra_ict_convert (tools/ict_convert); empty: the files embedded in
    // the library. Every file is checked against the SHA-256 its manifest records.
    std::string dataDirectory;
    bool isValid(std::string* why) const;
};

struct ScannedHeadSummary {
    size_t vertexCount = 0;
    size_t triangleCount = 0;
    size_t culledVertices = 0;  // vertices of the parts not drawn (kept: the kit's order)
    size_t hairVertices = 0;    // the hair shells, appended after the kit's vertices
    AutoRigSummary rig;
    std::string briefReport() const;
};

Result<Face> makeScannedHead(const ScannedHeadOptions& options = {}, ScannedHeadSummary* summary = nullptr);

// One expression shape of the vendored head (its ARKit name, e.g. "jawOpen") as per-vertex
// displacements in mm over the same vertices as makeScannedHead.
Result<std::vector<Vec3>> scannedHeadShape(const std::string& name, const ScannedHeadOptions& options = {});
// The names of every vendored expression shape, sorted.
Result<std::vector<std::string>> scannedHeadShapeNames(const ScannedHeadOptions& options = {});

}  // namespace labbra
