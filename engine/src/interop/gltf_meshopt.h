// glTF files as gltfpack writes them: EXT_meshopt_compression decoded before tinygltf reads the
// buffers (the importer and the asset animation both read such files).
#pragma once

#include <string>
#include <string_view>

#include "labbra/util/result.h"

namespace labbra {

// The .glb `bytes` with every EXT_meshopt_compression buffer view decoded into the binary chunk
// (glTF extension EXT_meshopt_compression: modes ATTRIBUTES, TRIANGLES, INDICES; filters
// OCTAHEDRAL, QUATERNION, EXPONENTIAL), its fallback buffers dropped and the extension removed
// from extensionsUsed and extensionsRequired: a plain .glb that reads as the compressed one
// means. A file without the extension comes back unchanged. Errors name `path` and the view.
Result<std::string> decodeMeshoptGlb(std::string_view bytes, const std::string& path);
// Whether a .glb or .gltf uses EXT_meshopt_compression (or its KHR_ twin).
bool usesMeshopt(std::string_view bytes);

}  // namespace labbra
