// glTF faces in (gltf.h): the mesh from a .glb/.gltf, the description and zones from JSON.
#include <cmath>
#include <cstring>
#include <filesystem>

#include <glm/geometric.hpp>
#include <tiny_gltf.h>

#include "atomic_file.h"
#include "labbra/gltf.h"
#include "labbra/head.h"

namespace labbra {

bool GltfFaceOptions::isValid(std::string* why) const {
    auto fail = [&](const std::string& m) { if (why) *why = m; return false; };
    if (gltfPath.empty()) return fail("a glTF file is required");
    if (descriptionPath.empty()) return fail(gltfPath + ": a face description (feature points, regions) is required");
    if (maxVertices < 3) return fail("maxVertices must be at least 3");
    return true;
}

namespace {

// Reads accessor `index` as floats (components per element), honouring byte strides and the
// normalised integer encodings glTF allows for colours.
Result<std::vector<float>> readFloats(const tinygltf::Model& m, int index, int components, const std::string& what) {
    if (index < 0 || size_t(index) >= m.accessors.size()) return makeError(what + ": no such accessor");
    const tinygltf::Accessor& a = m.accessors[size_t(index)];
    const int have = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    if (have != components && !(components == 4 && have == 3)) return makeError(what + ": expected " + std::to_string(components) + " components");
    if (a.bufferView < 0 || size_t(a.bufferView) >= m.bufferViews.size()) return makeError(what + ": accessor without a buffer view");
    const tinygltf::BufferView& v = m.bufferViews[size_t(a.bufferView)];
    if (v.buffer < 0 || size_t(v.buffer) >= m.buffers.size()) return makeError(what + ": buffer view without a buffer");
    const auto& data = m.buffers[size_t(v.buffer)].data;
    const int componentBytes = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
    if (componentBytes <= 0) return makeError(what + ": unknown component type");
    const size_t stride = v.byteStride ? v.byteStride : size_t(componentBytes * have);
    const size_t begin = v.byteOffset + a.byteOffset;
    if (a.count > 0 && (begin + (a.count - 1) * stride + size_t(componentBytes * have) > data.size() ||
                        begin + (a.count - 1) * stride + size_t(componentBytes * have) > v.byteOffset + v.byteLength))
        return makeError(what + ": accessor runs past its buffer");
    std::vector<float> out(a.count * size_t(components), 1.f);
    for (size_t i = 0; i < a.count; ++i)
        for (int c = 0; c < have; ++c) {
            const unsigned char* p = data.data() + begin + i * stride + size_t(c * componentBytes);
            float x = 0;
            switch (a.componentType) {
                case TINYGLTF_COMPONENT_TYPE_FLOAT: std::memcpy(&x, p, 4); break;
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: x = float(*p) / 255.f; break;
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                    uint16_t u;
                    std::memcpy(&u, p, 2);
                    x = float(u) / 65535.f;
                    break;
                }
                default: return makeError(what + ": unsupported component type " + std::to_string(a.componentType));
            }
            if (!std::isfinite(x)) return makeError(what + ": element " + std::to_string(i) + " is not a finite number");
            out[i * size_t(components) + size_t(c)] = x;
        }
    return out;
}

Result<std::vector<uint32_t>> readIndices(const tinygltf::Model& m, int index, size_t vertexCount, const std::string& what) {
    if (index < 0 || size_t(index) >= m.accessors.size()) return makeError(what + ": the mesh has no triangle indices");
    const tinygltf::Accessor& a = m.accessors[size_t(index)];
    if (a.bufferView < 0 || size_t(a.bufferView) >= m.bufferViews.size()) return makeError(what + ": index accessor without a buffer view");
    const tinygltf::BufferView& v = m.bufferViews[size_t(a.bufferView)];
    if (v.buffer < 0 || size_t(v.buffer) >= m.buffers.size()) return makeError(what + ": buffer view without a buffer");
    const auto& data = m.buffers[size_t(v.buffer)].data;
    const int bytes = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
    if (bytes != 1 && bytes != 2 && bytes != 4) return makeError(what + ": indices must be unsigned integers");
    const size_t stride = v.byteStride ? v.byteStride : size_t(bytes);
    const size_t begin = v.byteOffset + a.byteOffset;
    if (a.count > 0 && begin + (a.count - 1) * stride + size_t(bytes) > data.size()) return makeError(what + ": indices run past their buffer");
    if (a.count % 3 != 0) return makeError(what + ": the index count is not a multiple of 3");
    std::vector<uint32_t> out(a.count);
    for (size_t i = 0; i < a.count; ++i) {
        const unsigned char* p = data.data() + begin + i * stride;
        uint32_t x = 0;
        if (bytes == 1) x = *p;
        else if (bytes == 2) { uint16_t u; std::memcpy(&u, p, 2); x = u; }
        else std::memcpy(&x, p, 4);
        if (x >= vertexCount)
            return makeError(what + ": triangle " + std::to_string(i / 3) + " uses vertex " + std::to_string(x) + ", but the mesh has " +
                             std::to_string(vertexCount));
        out[i] = x;
    }
    return out;
}

Result<FaceMesh> parseGltfMesh(const tinygltf::Model& m, const std::string& path, size_t maxVertices) {
    // The face: the first node that holds a mesh.
    const tinygltf::Node* node = nullptr;
    for (const tinygltf::Node& n : m.nodes)
        if (n.mesh >= 0) {
            node = &n;
            break;
        }
    if (!node || size_t(node->mesh) >= m.meshes.size() || m.meshes[size_t(node->mesh)].primitives.empty())
        return makeError(path + ": no mesh");
    if (!node->matrix.empty() || !node->rotation.empty() || !node->translation.empty())
        return makeError(path + ": the face node has a rotation, translation or matrix; only a uniform scale is supported "
                                "(apply the transform to the mesh)");
    double scale = 1.0;
    if (!node->scale.empty()) {
        if (node->scale.size() != 3 || node->scale[0] != node->scale[1] || node->scale[1] != node->scale[2] || !(node->scale[0] > 0) ||
            !std::isfinite(node->scale[0]))
            return makeError(path + ": the face node's scale must be uniform and positive");
        scale = node->scale[0];
    }
    const double mmPerUnit = scale * 1000.0;  // glTF metres; exactly 1 for labbra's mm under 0.001
    const tinygltf::Primitive& prim = m.meshes[size_t(node->mesh)].primitives[0];
    if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) return makeError(path + ": the mesh is not made of triangles");
    auto pos = prim.attributes.find("POSITION");
    if (pos == prim.attributes.end()) return makeError(path + ": the mesh has no POSITION");
    if (pos->second >= 0 && size_t(pos->second) < m.accessors.size() && m.accessors[size_t(pos->second)].count > maxVertices)
        return makeError(path + ": " + std::to_string(m.accessors[size_t(pos->second)].count) + " vertices is more than the limit of " +
                         std::to_string(maxVertices));
    auto positions = readFloats(m, pos->second, 3, path + ": POSITION");
    if (!positions) return positions.error();
    const size_t n = positions->size() / 3;
    if (n < 3) return makeError(path + ": the mesh has fewer than 3 vertices");
    FaceMesh mesh;
    mesh.positions.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const glm::dvec3 p = glm::dvec3((*positions)[3 * i], (*positions)[3 * i + 1], (*positions)[3 * i + 2]) * mmPerUnit;
        if (!(std::fabs(p.x) < 1e6 && std::fabs(p.y) < 1e6 && std::fabs(p.z) < 1e6))
            return makeError(path + ": vertex " + std::to_string(i) + " is more than a kilometre away");
        mesh.positions[i] = glm::vec3(p);
    }
    auto indices = readIndices(m, prim.indices, n, path);
    if (!indices) return indices.error();
    mesh.indices = std::move(indices.value());
    if (mesh.indices.empty()) return makeError(path + ": the mesh has no triangles");
    for (size_t t = 0; t < mesh.indices.size() / 3; ++t) {
        const uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1], c = mesh.indices[3 * t + 2];
        const glm::vec3 e1 = mesh.positions[b] - mesh.positions[a], e2 = mesh.positions[c] - mesh.positions[a];
        if (a == b || b == c || a == c || glm::length(glm::cross(e1, e2)) < 1e-9f)
            return makeError(path + ": triangle " + std::to_string(t) + " is degenerate (vertices " + std::to_string(a) + ", " +
                             std::to_string(b) + ", " + std::to_string(c) + ")");
    }
    auto vec4s = [&](const char* name, glm::vec4 fallback) -> Result<std::vector<glm::vec4>> {
        std::vector<glm::vec4> out(n, fallback);
        auto at = prim.attributes.find(name);
        if (at == prim.attributes.end()) return out;
        auto f = readFloats(m, at->second, 4, path + ": " + name);
        if (!f) return f.error();
        if (f->size() != 4 * n) return makeError(path + ": " + name + " has a different count than POSITION");
        for (size_t i = 0; i < n; ++i) out[i] = glm::vec4((*f)[4 * i], (*f)[4 * i + 1], (*f)[4 * i + 2], (*f)[4 * i + 3]);
        return out;
    };
    auto colors = vec4s("COLOR_0", glm::vec4(0.8f, 0.6f, 0.5f, 0.3f));
    if (!colors) return colors.error();
    mesh.colors = std::move(colors.value());
    auto details = vec4s("_DETAILS", glm::vec4(-100.f, 0.f, 10.f, 0.f));  // no hair, brows or nostrils
    if (!details) return details.error();
    mesh.details = std::move(details.value());
    return mesh;
}

}  // namespace

Result<FaceMesh> parseGlbFaceMesh(std::string_view bytes, std::string_view sourceName, size_t maxVertices) {
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    const std::string source(sourceName);
    if (!loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                     static_cast<unsigned int>(bytes.size()), ""))
        return makeError(source + ": not a readable glTF file" + (err.empty() ? std::string() : " (" + err + ")"));
    return parseGltfMesh(m, source, maxVertices);
}

Result<Face> loadGltfFace(const GltfFaceOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError(why);
    const std::string& path = o.gltfPath;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return makeError(path + ": no such file");
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    const bool binary = path.ends_with(".glb");
    const bool loaded = binary ? loader.LoadBinaryFromFile(&m, &err, &warn, path) : loader.LoadASCIIFromFile(&m, &err, &warn, path);
    if (!loaded) return makeError(path + ": not a readable glTF file" + (err.empty() ? std::string() : " (" + err + ")"));
    auto mesh = parseGltfMesh(m, path, o.maxVertices);
    if (!mesh) return mesh.error();
    Face face;
    face.name = std::filesystem::path(path).stem().string();
    face.mesh = std::move(mesh.value());
    const size_t n = face.mesh.vertexCount();
    auto description = readFile(o.descriptionPath);
    if (!description) return description.error();
    auto parsed = parseFaceDescription(*description, o.descriptionPath, n);
    if (!parsed) return parsed.error();
    face.description = std::move(parsed.value());
    auto fapu = measureFapu(face.mesh, face.description);
    if (!fapu) return makeError(o.descriptionPath + ": " + fapu.error().message);
    face.fapu = fapu.value();
    std::string zonesText;
    std::string zonesName = "engine/data/default_head/zones.json";
    if (!o.zonesPath.empty()) {
        auto z = readFile(o.zonesPath);
        if (!z) return z.error();
        zonesText = std::move(z.value());
        zonesName = o.zonesPath;
    } else {
        zonesText = std::string(defaultZonesJson());
    }
    auto zones = parseZoneSet(zonesText, zonesName, face.description);
    if (!zones) return zones.error();
    face.zones = std::move(zones.value());
    if (auto st = validateFace(face); !st) return makeError(path + ": " + st.error().message);
    return face;
}

}  // namespace labbra
