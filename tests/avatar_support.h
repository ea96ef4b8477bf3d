// A game avatar the tests build themselves from the kit's data, made to look like a shipped
// one (Ready Player Me's conventions) and unlike the default head, so that nothing passes on
// the default head's vertex order or names: the head's vertices shuffled, the teeth a mesh of
// their own with their own jawOpen, ARKit names (eyeBlinkLeft, mouthSmileRight) beside
// viseme_* targets that are not ARKit's, centimetres under an armature scaled by 0.01 with the
// head 1.6 m up, the head skinned to a joint, sparse morph-target accessors; its feature points
// given by position, in millimetres where the scene puts them.
#pragma once

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <meshoptimizer.h>
#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

#include "labbra/face/scanned_head.h"
#include "labbra/mpeg4/mpeg4.h"

namespace labbra::test {

struct TestAvatar {
    std::string glb, description;
    Face source;                         // the default head it was made from
    std::vector<uint32_t> headVertexOf;  // the avatar's head-mesh vertex of each source vertex (not teeth)
    size_t headVertices = 0, teethVertices = 0;
    Vec3 offsetMm{0.f, 1600.f, 0.f};  // where the avatar stands, relative to the source
};

namespace avatar_detail {

inline int addView(tinygltf::Model& m, const void* bytes, size_t length) {
    auto& data = m.buffers[0].data;
    while (data.size() % 4) data.push_back(0);
    const size_t at = data.size();
    data.resize(at + length);
    std::memcpy(data.data() + at, bytes, length);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = at;
    view.byteLength = length;
    m.bufferViews.push_back(view);
    return int(m.bufferViews.size()) - 1;
}

inline int addAccessor(tinygltf::Model& m, int view, int componentType, int type, size_t count) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = componentType;
    a.type = type;
    a.count = count;
    m.accessors.push_back(a);
    return int(m.accessors.size()) - 1;
}

inline int addPositions(tinygltf::Model& m, const std::vector<float>& xyz) {
    const int a = addAccessor(m, addView(m, xyz.data(), xyz.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT,
                              TINYGLTF_TYPE_VEC3, xyz.size() / 3);
    std::vector<double> lo(3, 1e30), hi(3, -1e30);
    for (size_t i = 0; i < xyz.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], double(xyz[i]));
        hi[i % 3] = std::max(hi[i % 3], double(xyz[i]));
    }
    m.accessors[size_t(a)].minValues = lo;
    m.accessors[size_t(a)].maxValues = hi;
    return a;
}

// A morph target's displacements as a sparse accessor: zeros, then the moved vertices.
inline int addSparseTarget(tinygltf::Model& m, size_t count, const std::vector<uint32_t>& indices,
                           const std::vector<float>& values) {
    tinygltf::Accessor a;
    a.bufferView = -1;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.type = TINYGLTF_TYPE_VEC3;
    a.count = count;
    std::vector<double> lo(3, 0.0), hi(3, 0.0);
    for (size_t i = 0; i < values.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], double(values[i]));
        hi[i % 3] = std::max(hi[i % 3], double(values[i]));
    }
    a.minValues = lo;
    a.maxValues = hi;
    if (!indices.empty()) {
        a.sparse.isSparse = true;
        a.sparse.count = int(indices.size());
        a.sparse.indices.bufferView = addView(m, indices.data(), indices.size() * 4);
        a.sparse.indices.byteOffset = 0;
        a.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        a.sparse.values.bufferView = addView(m, values.data(), values.size() * 4);
        a.sparse.values.byteOffset = 0;
    }
    m.accessors.push_back(a);
    return int(m.accessors.size()) - 1;
}

// The kit's "mouthSmile_L" as Ready Player Me names it: "mouthSmileLeft".
inline std::string shippedName(const std::string& kitName) {
    if (kitName.size() > 2 && kitName.ends_with("_L")) return kitName.substr(0, kitName.size() - 2) + "Left";
    if (kitName.size() > 2 && kitName.ends_with("_R")) return kitName.substr(0, kitName.size() - 2) + "Right";
    return kitName;
}

}  // namespace avatar_detail

// Writes DIR/STEM.glb and DIR/STEM.face.json.
inline TestAvatar writeTestAvatar(const std::filesystem::path& dir, const std::string& stem) {
    using namespace avatar_detail;
    TestAvatar out;
    ScannedHeadSummary parts;
    auto made = makeScannedHead({}, &parts);
    if (!made) {
        ADD_FAILURE() << made.error().message;
        return out;
    }
    out.source = std::move(made.value());
    const Face& face = out.source;
    const size_t n = face.mesh.vertexCount();
    std::vector<bool> isTeeth(n, false);
    for (const ScannedHeadPart& p : parts.parts)
        if (p.name == "upper_teeth" || p.name == "lower_teeth")
            for (size_t v = p.firstVertex; v < p.firstVertex + p.vertexCount; ++v) isTeeth[v] = true;
    // Each mesh's vertices: the head's shuffled, the teeth's in order.
    std::vector<uint32_t> headOrder, teethOrder;
    for (uint32_t v = 0; v < n; ++v) (isTeeth[v] ? teethOrder : headOrder).push_back(v);
    std::mt19937 rng(7);
    std::shuffle(headOrder.begin(), headOrder.end(), rng);
    std::vector<int64_t> local(n, -1);
    for (size_t k = 0; k < headOrder.size(); ++k) local[headOrder[k]] = int64_t(k);
    for (size_t k = 0; k < teethOrder.size(); ++k) local[teethOrder[k]] = int64_t(k);
    out.headVertexOf.assign(n, UINT32_MAX);
    for (size_t k = 0; k < headOrder.size(); ++k) out.headVertexOf[headOrder[k]] = uint32_t(k);
    out.headVertices = headOrder.size();
    out.teethVertices = teethOrder.size();

    tinygltf::Model m;
    m.asset.version = "2.0";
    m.asset.generator = "labbra tests: a shipped-looking avatar";
    m.buffers.resize(1);
    const float cmPerMm = 0.1f;
    // Node 0: the armature (centimetres, the head 1.6 m up); 1: the head joint; 2, 3: the meshes.
    tinygltf::Node armature, joint, headNode, teethNode;
    armature.name = "Armature";
    armature.translation = {0.0, 1.6, 0.0};
    armature.scale = {0.01, 0.01, 0.01};
    armature.children = {1, 2, 3};
    // The head joint where the neck meets the skull (the default head's head pivot), in cm.
    joint.name = "Head";
    joint.translation = {0.0, -3.82, 1.59};
    headNode.name = "Wolf3D_Head";
    headNode.mesh = 0;
    headNode.skin = 0;
    teethNode.name = "Wolf3D_Teeth";
    teethNode.mesh = 1;
    m.nodes = {armature, joint, headNode, teethNode};
    m.scenes.resize(1);
    m.scenes[0].nodes = {0};
    m.defaultScene = 0;

    for (int part = 0; part < 2; ++part) {
        const std::vector<uint32_t>& order = part == 0 ? headOrder : teethOrder;
        std::vector<float> xyz, rgba;
        for (uint32_t v : order) {
            const Vec3 p = face.mesh.positions[v];
            for (float c : {p.x, p.y, p.z}) xyz.push_back(c * cmPerMm);
            const Vec4 c = face.mesh.colors[v];
            for (float x : {c.x, c.y, c.z, c.w}) rgba.push_back(x);
        }
        std::vector<uint32_t> indices;
        for (size_t t = 0; t < face.mesh.indices.size(); t += 3) {
            const uint32_t a = face.mesh.indices[t], b = face.mesh.indices[t + 1], c = face.mesh.indices[t + 2];
            if (isTeeth[a] != (part == 1)) continue;
            if (isTeeth[b] != isTeeth[a] || isTeeth[c] != isTeeth[a]) ADD_FAILURE() << "a triangle spans the teeth";
            for (uint32_t v : {a, b, c}) indices.push_back(uint32_t(local[v]));
        }
        tinygltf::Primitive prim;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        prim.attributes["POSITION"] = addPositions(m, xyz);
        prim.attributes["COLOR_0"] = addAccessor(m, addView(m, rgba.data(), rgba.size() * 4),
                                                 TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, order.size());
        prim.indices = addAccessor(m, addView(m, indices.data(), indices.size() * 4),
                                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
        if (part == 0) {
            std::vector<uint8_t> joints(order.size() * 4, 0);
            std::vector<float> weights(order.size() * 4, 0.f);
            for (size_t k = 0; k < order.size(); ++k) weights[k * 4] = 1.f;
            prim.attributes["JOINTS_0"] =
                addAccessor(m, addView(m, joints.data(), joints.size()), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                            TINYGLTF_TYPE_VEC4, order.size());
            prim.attributes["WEIGHTS_0"] = addAccessor(m, addView(m, weights.data(), weights.size() * 4),
                                                       TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, order.size());
        }
        // The kit's shapes under shipped names, those that move this mesh; two visemes beside them.
        std::vector<tinygltf::Value> names;
        auto addTarget = [&](const std::string& name, const MorphTarget& t, float scale) {
            std::vector<std::pair<uint32_t, Vec3>> moved;
            for (size_t k = 0; k < t.vertices.size(); ++k)
                if (isTeeth[t.vertices[k]] == (part == 1))
                    moved.push_back({uint32_t(local[t.vertices[k]]), t.deltasMm[k] * (cmPerMm * scale)});
            if (moved.empty()) return;
            std::sort(moved.begin(), moved.end(), [](auto& a, auto& b) { return a.first < b.first; });
            std::vector<uint32_t> at;
            std::vector<float> values;
            for (const auto& [v, d] : moved) {
                at.push_back(v);
                for (float c : {d.x, d.y, d.z}) values.push_back(c);
            }
            prim.targets.push_back({{"POSITION", addSparseTarget(m, order.size(), at, values)}});
            names.emplace_back(name);
        };
        for (const MorphTarget& t : face.morphTargets) {
            addTarget(shippedName(t.name), t, 1.f);
            if (t.name == "jawOpen") addTarget("viseme_aa", t, 0.6f);
            if (t.name == "mouthClose") addTarget("viseme_PP", t, 0.2f);
        }
        tinygltf::Mesh mesh;
        mesh.name = part == 0 ? "Wolf3D_Head" : "Wolf3D_Teeth";
        tinygltf::Value::Object extras;
        extras["targetNames"] = tinygltf::Value(names);
        mesh.extras = tinygltf::Value(extras);
        mesh.primitives.push_back(prim);
        m.meshes.push_back(mesh);
    }
    // The head's skin: one joint; its inverse bind matrix undoes the joint's own placement, so the
    // bind pose puts the head where the armature does.
    const float inverseBind[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 3.82f, -1.59f, 1};
    tinygltf::Skin skin;
    skin.joints = {1};
    skin.inverseBindMatrices = addAccessor(m, addView(m, inverseBind, sizeof inverseBind),
                                           TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 1);
    m.skins.push_back(skin);
    m.buffers[0].data.resize((m.buffers[0].data.size() + 3) / 4 * 4, 0);

    std::filesystem::create_directories(dir);
    out.glb = (dir / (stem + ".glb")).string();
    out.description = (dir / (stem + ".face.json")).string();
    tinygltf::TinyGLTF io;
    if (!io.WriteGltfSceneToFile(&m, out.glb, true, true, false, true)) ADD_FAILURE() << "could not write " << out.glb;
    // Feature points by position where the avatar stands (mm): no vertex index of the source.
    std::string fps = "{\"format\": \"labbra-face-description\", \"version\": 1, \"feature_points\": {";
    int written = 0;
    for (const auto& info : featurePointTable()) {
        if (!face.hasFeaturePoint(info.id)) continue;
        const Vec3 p = face.featurePoint(info.id) + out.offsetMm;
        char at[128];
        std::snprintf(at, sizeof at, "[%.6f, %.6f, %.6f]", double(p.x), double(p.y), double(p.z));
        fps += (written++ ? ", \"" : "\"") + info.id.toString() + "\": " + at;
    }
    std::FILE* f = std::fopen(out.description.c_str(), "wb");
    if (f) {
        const std::string text = fps + "}}";
        std::fwrite(text.data(), 1, text.size(), f);
        std::fclose(f);
    } else {
        ADD_FAILURE() << "could not write " << out.description;
    }
    return out;
}

// The avatar as gltfpack compresses it (EXT_meshopt_compression): every buffer view encoded in
// the binary chunk, index views as TRIANGLES and the rest as ATTRIBUTES of their accessors'
// element size, over a fallback buffer that holds nothing. Writes `compressedGlb`.
inline void writeMeshoptCompressed(const std::string& glb, const std::string& compressedGlb) {
    std::ifstream in(glb, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    uint32_t jsonLength = 0, binLength = 0;
    std::memcpy(&jsonLength, bytes.data() + 12, 4);
    std::memcpy(&binLength, bytes.data() + 20 + jsonLength, 4);
    nlohmann::json root = nlohmann::json::parse(bytes.substr(20, jsonLength));
    const std::string bin = bytes.substr(20 + jsonLength + 8, binLength);
    // Each view's element size and whether it holds triangle indices, from what refers to it.
    std::vector<size_t> stride(root["bufferViews"].size(), 0);
    std::vector<bool> triangles(root["bufferViews"].size(), false);
    auto elementBytes = [](const nlohmann::json& a) {
        const int components = tinygltf::GetNumComponentsInType(a["type"] == "SCALAR" ? TINYGLTF_TYPE_SCALAR
                                                                : a["type"] == "VEC3" ? TINYGLTF_TYPE_VEC3
                                                                : a["type"] == "VEC4" ? TINYGLTF_TYPE_VEC4
                                                                                      : TINYGLTF_TYPE_MAT4);
        return size_t(components * tinygltf::GetComponentSizeInBytes(a["componentType"].get<uint32_t>()));
    };
    for (const auto& a : root["accessors"]) {
        if (a.contains("bufferView")) stride[a["bufferView"].get<size_t>()] = elementBytes(a);
        if (a.contains("sparse")) {
            stride[a["sparse"]["indices"]["bufferView"].get<size_t>()] =
                size_t(tinygltf::GetComponentSizeInBytes(a["sparse"]["indices"]["componentType"].get<uint32_t>()));
            stride[a["sparse"]["values"]["bufferView"].get<size_t>()] = elementBytes(a);
        }
    }
    for (const auto& mesh : root["meshes"])
        for (const auto& prim : mesh["primitives"])
            triangles[root["accessors"][prim["indices"].get<size_t>()]["bufferView"].get<size_t>()] = true;
    std::string compressed;
    for (size_t v = 0; v < root["bufferViews"].size(); ++v) {
        auto& view = root["bufferViews"][v];
        const size_t offset = view.value("byteOffset", size_t(0)), length = view["byteLength"].get<size_t>();
        const size_t elementSize = stride[v], count = length / elementSize;
        std::vector<unsigned char> encoded;
        std::string mode = "ATTRIBUTES";
        if (!triangles[v] && elementSize % 4 != 0) {
            // Not encodable as attributes (16-bit sparse indices): kept as they are, in the chunk.
            while (compressed.size() % 4) compressed.push_back('\0');
            view["buffer"] = 0;
            view["byteOffset"] = compressed.size();
            compressed.append(bin.data() + offset, length);
            continue;
        }
        if (triangles[v]) {
            mode = "TRIANGLES";
            std::vector<unsigned int> indices(count);
            for (size_t k = 0; k < count; ++k) {
                uint32_t x = 0;
                std::memcpy(&x, bin.data() + offset + k * elementSize, elementSize);
                indices[k] = x;
            }
            encoded.resize(meshopt_encodeIndexBufferBound(count, count));
            encoded.resize(meshopt_encodeIndexBuffer(encoded.data(), encoded.size(), indices.data(), count));
        } else {
            encoded.resize(meshopt_encodeVertexBufferBound(count, elementSize));
            encoded.resize(
                meshopt_encodeVertexBuffer(encoded.data(), encoded.size(), bin.data() + offset, count, elementSize));
        }
        while (compressed.size() % 4) compressed.push_back('\0');
        nlohmann::json ext = {{"buffer", 0},
                              {"byteOffset", compressed.size()},
                              {"byteLength", encoded.size()},
                              {"byteStride", elementSize},
                              {"count", count},
                              {"mode", mode}};
        compressed.append(reinterpret_cast<const char*>(encoded.data()), encoded.size());
        view["buffer"] = 1;
        view["extensions"] = {{"EXT_meshopt_compression", ext}};
    }
    while (compressed.size() % 4) compressed.push_back('\0');
    root["buffers"] = nlohmann::json::array(
        {{{"byteLength", compressed.size()}},
         {{"byteLength", bin.size()}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}});
    root["extensionsUsed"] = {"EXT_meshopt_compression"};
    root["extensionsRequired"] = {"EXT_meshopt_compression"};
    std::string json = root.dump();
    while (json.size() % 4) json.push_back(' ');
    std::string out = "glTF";
    auto put32 = [&](uint32_t x) { out.append(reinterpret_cast<const char*>(&x), 4); };
    put32(2);
    put32(uint32_t(12 + 8 + json.size() + 8 + compressed.size()));
    put32(uint32_t(json.size()));
    out += "JSON" + json;
    put32(uint32_t(compressed.size()));
    out.append("BIN\0", 4);
    out += compressed;
    std::ofstream(compressedGlb, std::ios::binary) << out;
}

}  // namespace labbra::test
