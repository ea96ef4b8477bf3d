// EXT_meshopt_compression decoded with Debian's libmeshoptimizer (gltf_meshopt.h).
#include "interop/gltf_meshopt.h"

#include <cstdint>
#include <cstring>
#include <vector>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

namespace labbra {

namespace {

struct Glb {
    nlohmann::json json;
    std::string bin;
    bool hasBin = false;
};

// The JSON and BIN chunks of a .glb (glTF 2.0, 4.4); nullopt when it is not one.
std::optional<Glb> splitGlb(std::string_view bytes) {
    if (bytes.size() < 20 || bytes.substr(0, 4) != "glTF") return std::nullopt;
    uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, bytes.data() + 12, 4);
    if (bytes.substr(16, 4) != "JSON" || jsonLength > bytes.size() - 20) return std::nullopt;
    Glb g;
    g.json = nlohmann::json::parse(bytes.substr(20, jsonLength), nullptr, false);
    if (!g.json.is_object()) return std::nullopt;
    const size_t at = 20 + size_t(jsonLength);
    if (bytes.size() >= at + 8) {
        uint32_t binLength = 0;
        std::memcpy(&binLength, bytes.data() + at, 4);
        if (bytes.substr(at + 4, 4) == std::string_view("BIN\0", 4) && binLength <= bytes.size() - at - 8) {
            g.bin = std::string(bytes.substr(at + 8, binLength));
            g.hasBin = true;
        }
    }
    return g;
}

bool namesMeshopt(const nlohmann::json& list) {
    if (!list.is_array()) return false;
    for (const auto& e : list)
        if (e.is_string() &&
            (e.get<std::string>() == "EXT_meshopt_compression" || e.get<std::string>() == "KHR_meshopt_compression"))
            return true;
    return false;
}

size_t sizeField(const nlohmann::json& o, const char* key, size_t fallback, bool& ok) {
    if (!o.contains(key)) return fallback;
    if (!o[key].is_number_unsigned() && !(o[key].is_number_integer() && o[key].get<int64_t>() >= 0)) {
        ok = false;
        return 0;
    }
    return size_t(o[key].get<uint64_t>());
}

void removeName(nlohmann::json& root, const char* key) {
    if (!root.contains(key) || !root[key].is_array()) return;
    nlohmann::json kept = nlohmann::json::array();
    for (const auto& e : root[key])
        if (!(e.is_string() &&
              (e.get<std::string>() == "EXT_meshopt_compression" || e.get<std::string>() == "KHR_meshopt_compression")))
            kept.push_back(e);
    if (kept.empty())
        root.erase(key);
    else
        root[key] = kept;
}

}  // namespace

bool usesMeshopt(std::string_view bytes) {
    std::string_view json = bytes;
    if (auto g = splitGlb(bytes)) return namesMeshopt(g->json.value("extensionsUsed", nlohmann::json()));
    const auto root = nlohmann::json::parse(json, nullptr, false);
    return root.is_object() && namesMeshopt(root.value("extensionsUsed", nlohmann::json()));
}

Result<std::string> decodeMeshoptGlb(std::string_view bytes, const std::string& path) {
    auto glb = splitGlb(bytes);
    if (!glb) return std::string(bytes);
    nlohmann::json& root = glb->json;
    if (!namesMeshopt(root.value("extensionsUsed", nlohmann::json()))) return std::string(bytes);
    if (!root.contains("buffers") || !root["buffers"].is_array() || !root.contains("bufferViews") ||
        !root["bufferViews"].is_array())
        return makeError(path + ": EXT_meshopt_compression without buffers or buffer views");
    auto& buffers = root["buffers"];
    auto& views = root["bufferViews"];
    if (buffers.empty() || !buffers[0].is_object())
        return makeError(path + ": EXT_meshopt_compression: buffer 0 (the binary chunk) is not an object");
    bool decodedAny = false;
    constexpr size_t kMostDecodedBytes = size_t(1) << 30;  // in all: the .glb's 32-bit lengths hold it
    // The binary chunk is buffer 0 (the one without a uri); the decoded views go after it.
    std::string out = glb->bin;
    for (size_t v = 0; v < views.size(); ++v) {
        auto& view = views[v];
        if (!view.is_object() || !view.contains("extensions") || !view["extensions"].is_object()) continue;
        const char* key = view["extensions"].contains("EXT_meshopt_compression")   ? "EXT_meshopt_compression"
                          : view["extensions"].contains("KHR_meshopt_compression") ? "KHR_meshopt_compression"
                                                                                   : nullptr;
        if (!key) continue;
        const std::string what = path + ": buffer view " + std::to_string(v) + " (" + key + ")";
        const auto& ext = view["extensions"][key];
        if (!ext.is_object()) return makeError(what + ": not an object");
        bool ok = true;
        const size_t buffer = sizeField(ext, "buffer", SIZE_MAX, ok), offset = sizeField(ext, "byteOffset", 0, ok),
                     length = sizeField(ext, "byteLength", SIZE_MAX, ok), stride = sizeField(ext, "byteStride", 0, ok),
                     count = sizeField(ext, "count", SIZE_MAX, ok);
        if (!ok || buffer == SIZE_MAX || length == SIZE_MAX || count == SIZE_MAX || stride == 0)
            return makeError(what + ": buffer, byteLength, byteStride and count are required whole numbers");
        const std::string mode = ext.contains("mode") && ext["mode"].is_string() ? ext["mode"].get<std::string>() : "";
        const std::string filter =
            ext.contains("filter") && ext["filter"].is_string() ? ext["filter"].get<std::string>() : "NONE";
        if (buffer >= buffers.size() || !buffers[buffer].is_object() || buffers[buffer].contains("uri") ||
            !glb->hasBin || buffer != 0)
            return makeError(what + ": its data must be in the file's binary chunk (buffer 0)");
        if (offset > glb->bin.size() || length > glb->bin.size() - offset)
            return makeError(what + ": the compressed data runs past the binary chunk");
        if (count > (size_t(1) << 28) || stride > 256 || count * stride > (size_t(1) << 30))
            return makeError(what + ": " + std::to_string(count) + " elements of " + std::to_string(stride) +
                             " bytes is more than labbra decodes");
        if (count * stride > kMostDecodedBytes - std::min(kMostDecodedBytes, out.size()))
            return makeError(what + ": the decoded views come to more than labbra reads (1 GiB)");
        std::vector<unsigned char> decoded(count * stride);
        const auto* src = reinterpret_cast<const unsigned char*>(glb->bin.data() + offset);
        int rc = -1;
        if (mode == "ATTRIBUTES") {
            if (stride % 4 != 0) return makeError(what + ": ATTRIBUTES needs a byteStride that is a multiple of 4");
            rc = meshopt_decodeVertexBuffer(decoded.data(), count, stride, src, length);
        } else if (mode == "TRIANGLES" || mode == "INDICES") {
            if (stride != 2 && stride != 4) return makeError(what + ": " + mode + " needs a byteStride of 2 or 4");
            if (mode == "TRIANGLES" && count % 3 != 0) return makeError(what + ": TRIANGLES needs a count of 3 n");
            rc = mode == "TRIANGLES" ? meshopt_decodeIndexBuffer(decoded.data(), count, stride, src, length)
                                     : meshopt_decodeIndexSequence(decoded.data(), count, stride, src, length);
        } else {
            return makeError(what + ": unknown mode '" + mode + "' (ATTRIBUTES, TRIANGLES or INDICES)");
        }
        if (rc != 0)
            return makeError(what + ": the compressed data does not decode (meshoptimizer error " + std::to_string(rc) +
                             ")");
        if (filter != "NONE" && (mode != "ATTRIBUTES" || stride % 4 != 0))
            return makeError(what + ": a filter needs mode ATTRIBUTES and a byteStride that is a multiple of 4");
        if (filter == "OCTAHEDRAL") {
            if (stride != 4 && stride != 8) return makeError(what + ": OCTAHEDRAL needs a byteStride of 4 or 8");
            meshopt_decodeFilterOct(decoded.data(), count, stride);
        } else if (filter == "QUATERNION") {
            if (stride != 8) return makeError(what + ": QUATERNION needs a byteStride of 8");
            meshopt_decodeFilterQuat(decoded.data(), count, stride);
        } else if (filter == "EXPONENTIAL") {
            meshopt_decodeFilterExp(decoded.data(), count, stride);
        } else if (filter != "NONE") {
            return makeError(what + ": unknown filter '" + filter + "'");
        }
        while (out.size() % 4) out.push_back('\0');
        // The view now holds the decoded bytes, in buffer 0; its stride stays what it said.
        view["buffer"] = 0;
        view["byteOffset"] = out.size();
        view["byteLength"] = decoded.size();
        out.append(reinterpret_cast<const char*>(decoded.data()), decoded.size());
        view["extensions"].erase(key);
        if (view["extensions"].empty()) view.erase("extensions");
        decodedAny = true;
    }
    // Nothing compressed after all: the file as it came.
    if (!decodedAny) return std::string(bytes);
    // The fallback buffers (no data of their own) are no longer referred to: dropped, and the
    // views' buffer indices moved down past them.
    std::vector<int64_t> newIndex(buffers.size(), -1);
    nlohmann::json kept = nlohmann::json::array();
    for (size_t b = 0; b < buffers.size(); ++b) {
        bool used = b == 0;
        for (const auto& view : views)
            if (view.is_object() && view.contains("buffer") && view["buffer"].is_number_integer() &&
                view["buffer"].get<int64_t>() == int64_t(b))
                used = true;
        if (!used) continue;
        newIndex[b] = int64_t(kept.size());
        kept.push_back(buffers[b]);
    }
    for (auto& view : views)
        if (view.is_object() && view.contains("buffer") && view["buffer"].is_number_integer()) {
            const int64_t b = view["buffer"].get<int64_t>();
            if (b >= 0 && size_t(b) < newIndex.size() && newIndex[size_t(b)] >= 0) view["buffer"] = newIndex[size_t(b)];
        }
    while (out.size() % 4) out.push_back('\0');
    kept[0]["byteLength"] = out.size();
    root["buffers"] = kept;
    removeName(root, "extensionsUsed");
    removeName(root, "extensionsRequired");
    std::string json = root.dump();
    while (json.size() % 4) json.push_back(' ');
    std::string glbOut = "glTF";
    auto put32 = [&](uint32_t x) { glbOut.append(reinterpret_cast<const char*>(&x), 4); };
    put32(2);
    put32(uint32_t(12 + 8 + json.size() + 8 + out.size()));
    put32(uint32_t(json.size()));
    glbOut += "JSON";
    glbOut += json;
    put32(uint32_t(out.size()));
    glbOut.append("BIN\0", 4);
    glbOut += out;
    return glbOut;
}

}  // namespace labbra
