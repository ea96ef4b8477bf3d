// The names of a glTF mesh's morph targets, as the importer and the asset animation read them.
#pragma once

#include <string>
#include <vector>

#include <tiny_gltf.h>

namespace labbra {

// A mesh's extras.targetNames (the convention Blender, three.js and Ready Player Me follow), else
// "target K".
inline std::vector<std::string> gltfTargetNames(const tinygltf::Mesh& mesh, size_t count) {
    std::vector<std::string> names;
    // tinygltf's Value::Get(key) asserts an object (a mesh without extras has a null one).
    static const tinygltf::Value none;
    const tinygltf::Value& listed =
        mesh.extras.IsObject() && mesh.extras.Has("targetNames") ? mesh.extras.Get("targetNames") : none;
    for (size_t k = 0; k < count; ++k) {
        std::string name;
        if (listed.IsArray() && k < listed.ArrayLen() && listed.Get(int(k)).IsString())
            name = listed.Get(int(k)).Get<std::string>();
        names.push_back(name.empty() ? "target " + std::to_string(k) : name);
    }
    return names;
}

}  // namespace labbra
