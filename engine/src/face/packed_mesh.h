// The compact binary files of a vendored scanned head (docs/default_head.md): one neutral mesh with
// quantised positions in mm, UVs and polygons, and sparse quantised shape deltas (expressions,
// later identity modes) over the same vertex order. One definition of the format, shared by the
// converter (tools/ict_convert) and the engine. Both decoders are fuzzed: a user may regenerate
// or replace the files.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/util/result.h"
#include "labbra/util/vec.h"

namespace labbra {

// Positions are integers times a step (0.01 mm keeps a 65 cm cube in int16 with 5 um error).
struct PackedMesh {
    float positionStepMm = 0.01f;
    float uvStep = 1.f / 8192.f;  // UV tiles 0..8 in uint16
    std::vector<std::array<int16_t, 3>> positions;
    std::vector<std::array<uint16_t, 2>> uvs;
    std::vector<uint8_t> polygonSizes;     // 3 or 4 corners
    std::vector<uint16_t> polygonCorners;  // vertex indices, polygon after polygon
    size_t vertexCount() const { return positions.size(); }
    Vec3 positionMm(size_t vertex) const;
};

// A sparse displacement of some vertices of a mesh with `baseVertexCount` vertices.
struct PackedShape {
    uint32_t baseVertexCount = 0;
    float stepMm = 0.01f;
    std::vector<uint16_t> vertices;              // strictly increasing
    std::vector<std::array<int16_t, 3>> deltas;  // per listed vertex, in steps
};

// A displacement of every vertex (an identity mode), compressed: in steps, each coordinate's
// plane taken as differences along the vertex order (neighbouring vertices move alike), its low
// bytes then its high bytes, deflated. 40 kB a mode of the ICT head instead of 160 kB.
struct DenseShape {
    float stepMm = 0.01f;
    std::vector<std::array<int16_t, 3>> deltas;  // per vertex, in steps
};

std::string encodePackedMesh(const PackedMesh& mesh);
std::string encodeDenseShape(const DenseShape& shape);
Result<DenseShape> decodeDenseShape(std::string_view bytes, std::string_view sourceName, size_t baseVertexCount);
std::string encodePackedShape(const PackedShape& shape);
// `sourceName` names the file in errors; every count and index is checked against the bytes.
Result<PackedMesh> decodePackedMesh(std::string_view bytes, std::string_view sourceName);
Result<PackedShape> decodePackedShape(std::string_view bytes, std::string_view sourceName, size_t baseVertexCount);

// The shape as dense per-vertex displacements in mm.
std::vector<Vec3> shapeDisplacementsMm(const PackedShape& shape);

}  // namespace labbra
