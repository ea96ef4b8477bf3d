// Little-endian layouts (docs/default_head.md):
//   mesh:  "LBPMESH1" u32 vertices u32 polygons f32 positionStepMm f32 uvStep
//          i16[3 * vertices] u16[2 * vertices] u8[polygons] u16[sum of sizes]
//   shape: "LBPSHAP1" u32 baseVertices u32 moved f32 stepMm u16[moved] i16[3 * moved]
//   dense shape: "LBPDENS1" u32 vertices f32 stepMm u32 deflatedBytes, then a zlib stream of
//          3 planes (x, y, z) of u16 differences along the vertex order (modulo 2^16), each plane
//          its low bytes then its high bytes
#include "face/packed_mesh.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>

#include <stb/stb_image.h>

// Debian's libstb builds stb_image_write's deflate, but its header declares it only in the
// implementation part.
extern "C" unsigned char* stbi_zlib_compress(unsigned char* data, int dataLength, int* outLength, int quality);

namespace labbra {
namespace {

constexpr std::string_view kMeshMagic = "LBPMESH1";
constexpr std::string_view kShapeMagic = "LBPSHAP1";
constexpr std::string_view kDenseMagic = "LBPDENS1";
constexpr uint32_t kMaxVertices = 65535;  // indices are uint16

template <class T>
void put(std::string& out, T value) {
    char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    out.append(bytes, sizeof(T));
}

// Reads fixed-size values from a byte range; every read is bounds-checked.
class ByteReader {
public:
    ByteReader(std::string_view bytes, std::string_view source) : bytes_(bytes), source_(source) {}
    template <class T>
    bool read(T& value) {
        if (bytes_.size() - offset_ < sizeof(T)) return false;
        std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
        offset_ += sizeof(T);
        return true;
    }
    bool skipMagic(std::string_view magic) {
        if (bytes_.substr(0, magic.size()) != magic) return false;
        offset_ = magic.size();
        return true;
    }
    size_t remaining() const { return bytes_.size() - offset_; }
    Error fail(const std::string& why) const {
        return Error{std::string(source_) + ": byte " + std::to_string(offset_) + ": " + why};
    }

private:
    std::string_view bytes_;
    std::string_view source_;
    size_t offset_ = 0;
};

bool validStep(float step) { return std::isfinite(step) && step > 0.f && step <= 1.f; }

}  // namespace

Vec3 PackedMesh::positionMm(size_t vertex) const {
    const auto& p = positions[vertex];
    return Vec3{p[0] * positionStepMm, p[1] * positionStepMm, p[2] * positionStepMm};
}

std::string encodePackedMesh(const PackedMesh& mesh) {
    std::string out(kMeshMagic);
    put<uint32_t>(out, static_cast<uint32_t>(mesh.positions.size()));
    put<uint32_t>(out, static_cast<uint32_t>(mesh.polygonSizes.size()));
    put<float>(out, mesh.positionStepMm);
    put<float>(out, mesh.uvStep);
    for (const auto& p : mesh.positions)
        for (int16_t c : p) put(out, c);
    for (const auto& uv : mesh.uvs)
        for (uint16_t c : uv) put(out, c);
    for (uint8_t s : mesh.polygonSizes) put(out, s);
    for (uint16_t i : mesh.polygonCorners) put(out, i);
    return out;
}

std::string encodePackedShape(const PackedShape& shape) {
    std::string out(kShapeMagic);
    put<uint32_t>(out, shape.baseVertexCount);
    put<uint32_t>(out, static_cast<uint32_t>(shape.vertices.size()));
    put<float>(out, shape.stepMm);
    for (uint16_t v : shape.vertices) put(out, v);
    for (const auto& d : shape.deltas)
        for (int16_t c : d) put(out, c);
    return out;
}

Result<PackedMesh> decodePackedMesh(std::string_view bytes, std::string_view sourceName) {
    ByteReader in(bytes, sourceName);
    if (!in.skipMagic(kMeshMagic)) return in.fail("not a packed mesh (expected the magic LBPMESH1)");
    uint32_t vertexCount = 0, polygonCount = 0;
    PackedMesh mesh;
    if (!in.read(vertexCount) || !in.read(polygonCount) || !in.read(mesh.positionStepMm) || !in.read(mesh.uvStep))
        return in.fail("truncated header");
    if (vertexCount == 0 || vertexCount > kMaxVertices)
        return in.fail("vertex count " + std::to_string(vertexCount) + " outside 1.." + std::to_string(kMaxVertices));
    if (!validStep(mesh.positionStepMm) || !validStep(mesh.uvStep)) return in.fail("quantisation step not in (0, 1]");
    // Sizes first, so a lying count cannot make us allocate more than the file holds.
    const size_t fixedBytes = size_t(vertexCount) * (6 + 4) + polygonCount;
    if (in.remaining() < fixedBytes) return in.fail("truncated: the header promises more data than the file holds");
    mesh.positions.resize(vertexCount);
    mesh.uvs.resize(vertexCount);
    for (auto& p : mesh.positions)
        for (int16_t& c : p) (void)in.read(c);
    for (auto& uv : mesh.uvs)
        for (uint16_t& c : uv) (void)in.read(c);
    mesh.polygonSizes.resize(polygonCount);
    size_t corners = 0;
    for (uint32_t i = 0; i < polygonCount; ++i) {
        (void)in.read(mesh.polygonSizes[i]);
        if (mesh.polygonSizes[i] != 3 && mesh.polygonSizes[i] != 4)
            return in.fail("polygon " + std::to_string(i) + " has " + std::to_string(mesh.polygonSizes[i]) +
                           " corners (3 or 4 expected)");
        corners += mesh.polygonSizes[i];
    }
    if (in.remaining() != corners * 2)
        return in.fail("expected " + std::to_string(corners * 2) + " bytes of polygon corners, found " +
                       std::to_string(in.remaining()));
    mesh.polygonCorners.resize(corners);
    for (size_t i = 0; i < corners; ++i) {
        (void)in.read(mesh.polygonCorners[i]);
        if (mesh.polygonCorners[i] >= vertexCount)
            return in.fail("corner " + std::to_string(i) + " names vertex " + std::to_string(mesh.polygonCorners[i]) +
                           " of " + std::to_string(vertexCount));
    }
    return mesh;
}

Result<PackedShape> decodePackedShape(std::string_view bytes, std::string_view sourceName, size_t baseVertexCount) {
    ByteReader in(bytes, sourceName);
    if (!in.skipMagic(kShapeMagic)) return in.fail("not a packed shape (expected the magic LBPSHAP1)");
    PackedShape shape;
    uint32_t moved = 0;
    if (!in.read(shape.baseVertexCount) || !in.read(moved) || !in.read(shape.stepMm))
        return in.fail("truncated header");
    if (shape.baseVertexCount != baseVertexCount)
        return in.fail("made for a mesh of " + std::to_string(shape.baseVertexCount) + " vertices, this one has " +
                       std::to_string(baseVertexCount));
    if (moved > shape.baseVertexCount) return in.fail("moves more vertices than the mesh has");
    if (!validStep(shape.stepMm)) return in.fail("quantisation step not in (0, 1]");
    if (in.remaining() != size_t(moved) * 8)
        return in.fail("expected " + std::to_string(size_t(moved) * 8) + " bytes of vertices and deltas, found " +
                       std::to_string(in.remaining()));
    shape.vertices.resize(moved);
    shape.deltas.resize(moved);
    for (uint32_t i = 0; i < moved; ++i) {
        (void)in.read(shape.vertices[i]);
        if (shape.vertices[i] >= shape.baseVertexCount || (i > 0 && shape.vertices[i] <= shape.vertices[i - 1]))
            return in.fail("vertex list entry " + std::to_string(i) + " is out of range or not increasing");
    }
    for (auto& d : shape.deltas)
        for (int16_t& c : d) (void)in.read(c);
    return shape;
}

std::vector<Vec3> shapeDisplacementsMm(const PackedShape& shape) {
    std::vector<Vec3> out(shape.baseVertexCount, Vec3{0.f, 0.f, 0.f});
    for (size_t i = 0; i < shape.vertices.size(); ++i) {
        const auto& d = shape.deltas[i];
        out[shape.vertices[i]] = Vec3{d[0] * shape.stepMm, d[1] * shape.stepMm, d[2] * shape.stepMm};
    }
    return out;
}

}  // namespace labbra

namespace labbra {

std::string encodeDenseShape(const DenseShape& shape) {
    const size_t n = shape.deltas.size();
    std::string planes(n * 6, '\0');
    for (int c = 0; c < 3; ++c) {
        uint16_t previous = 0;
        for (size_t v = 0; v < n; ++v) {
            const auto value = static_cast<uint16_t>(shape.deltas[v][c]);
            const auto difference = static_cast<uint16_t>(value - previous);
            previous = value;
            planes[size_t(c) * n * 2 + v] = static_cast<char>(difference & 0xff);
            planes[size_t(c) * n * 2 + n + v] = static_cast<char>(difference >> 8);
        }
    }
    int deflatedBytes = 0;
    unsigned char* deflated =
        stbi_zlib_compress(reinterpret_cast<unsigned char*>(planes.data()), int(planes.size()), &deflatedBytes, 64);
    std::string out(kDenseMagic);
    put<uint32_t>(out, static_cast<uint32_t>(n));
    put<float>(out, shape.stepMm);
    put<uint32_t>(out, static_cast<uint32_t>(deflatedBytes));
    out.append(reinterpret_cast<const char*>(deflated), size_t(deflatedBytes));
    std::free(deflated);
    return out;
}

Result<DenseShape> decodeDenseShape(std::string_view bytes, std::string_view sourceName, size_t baseVertexCount) {
    ByteReader in(bytes, sourceName);
    if (!in.skipMagic(kDenseMagic)) return in.fail("not a dense shape (expected the magic LBPDENS1)");
    uint32_t vertexCount = 0, deflatedBytes = 0;
    DenseShape shape;
    if (!in.read(vertexCount) || !in.read(shape.stepMm) || !in.read(deflatedBytes)) return in.fail("truncated header");
    if (vertexCount != baseVertexCount)
        return in.fail("made for a mesh of " + std::to_string(vertexCount) + " vertices, this one has " +
                       std::to_string(baseVertexCount));
    if (!validStep(shape.stepMm)) return in.fail("quantisation step not in (0, 1]");
    if (in.remaining() != deflatedBytes)
        return in.fail("expected " + std::to_string(deflatedBytes) + " deflated bytes, found " +
                       std::to_string(in.remaining()));
    const size_t n = vertexCount;
    // Inflated into a buffer of exactly the planes' size: a stream that holds more or less is
    // refused, and no count in the file decides how much is allocated beyond it.
    std::string planes(n * 6 + 1, '\0');
    const int inflated = stbi_zlib_decode_buffer(planes.data(), int(planes.size()),
                                                 bytes.data() + (bytes.size() - deflatedBytes), int(deflatedBytes));
    if (inflated != int(n * 6))
        return in.fail(inflated < 0 ? std::string("the deflated stream is corrupt")
                                    : "the deflated stream holds " + std::to_string(inflated) + " bytes, expected " +
                                          std::to_string(n * 6));
    shape.deltas.resize(n);
    for (int c = 0; c < 3; ++c) {
        uint16_t value = 0;
        for (size_t v = 0; v < n; ++v) {
            const auto low = static_cast<uint8_t>(planes[size_t(c) * n * 2 + v]);
            const auto high = static_cast<uint8_t>(planes[size_t(c) * n * 2 + n + v]);
            value = static_cast<uint16_t>(value + (low | (high << 8)));
            shape.deltas[v][c] = static_cast<int16_t>(value);
        }
    }
    return shape;
}

}  // namespace labbra
