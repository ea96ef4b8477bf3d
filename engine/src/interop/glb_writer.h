// Writing a tinygltf model as a .glb atomically, for the exporters (gltf_export, asset_animation).
#pragma once

#include <filesystem>
#include <string>

#include <tiny_gltf.h>

#include "labbra/util/result.h"

namespace labbra {

// A temporary file beside `output`, then renamed over it: a failed write leaves nothing behind.
// `embedImages`: images without a buffer view are encoded into the file (labbra's own exports).
inline Status writeGlbAtomically(tinygltf::Model& model, const std::string& output, bool embedImages) {
    namespace fs = std::filesystem;
    const fs::path out(output);
    const fs::path dir = out.has_parent_path() ? out.parent_path() : fs::path(".");
    const fs::path tmp = dir / ("." + out.filename().string() + ".tmp.glb");
    std::error_code ec;
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToFile(&model, tmp.string(), embedImages, true, false, true)) {
        fs::remove(tmp, ec);
        return makeError(output + ": cannot write the glTF file");
    }
    fs::rename(tmp, out, ec);
    if (ec) {
        fs::remove(tmp, ec);
        return makeError(output + ": cannot move the finished file into place");
    }
    return {};
}

}  // namespace labbra
