// glTF 2.0 export: the neutral face as a mesh, the FAPs an animation uses as morph targets, the
// animation as morph-weight channels at the frame rate (gltf.h).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include <tiny_gltf.h>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "interop/glb_writer.h"
#include "labbra/interop/gltf.h"
#include "labbra/util/files.h"
#include "labbra/util/image.h"
#include "util/glm_bridge.h"
#include "util/options.h"

namespace labbra {

namespace fs = std::filesystem;

bool GltfExportOptions::isValid(std::string* why) const {
    if (output.empty()) return invalid(why, "an output .glb is required");
    if (!output.ends_with(".glb")) return invalid(why, output + ": the glTF export writes binary glTF (.glb)");
    if (!(fps > 0 && fps <= 1000)) return invalid(why, "fps must be in (0, 1000]");
    return true;
}

namespace {

// glTF's unit is the metre: the vertices stay in millimetres (bit for bit what the engine
// deforms) and the node scales them by 0.001.
constexpr double kMetresPerMm = 0.001;

// What a target's weight follows: FAP n (its number), or the face's own morph target t
// (kOwnTarget + t, FapFrame::morphWeights; a head driven through its blendshapes).
constexpr int kOwnTarget = 1000;
float channelValue(const FapFrame& f, int channel) {
    return channel >= kOwnTarget ? f.morphWeights[size_t(channel - kOwnTarget)] : f[channel];
}
void setChannel(FapFrame& f, int channel, float value) {
    if (channel >= kOwnTarget)
        f.morphWeights[size_t(channel - kOwnTarget)] = value;
    else
        f[channel] = value;
}

struct Target {
    std::string name;
    int fap = 0;  // the channel (channelValue)
    // 1: weight v / U; 2: (v / U)^2; 4: (v / U)^3; 3: cross term, (v / U)(v2 / U2); 5 and 6: the
    // positive and negative halves, max(v / U, 0) and -min(v / U, 0), of a FAP whose motion
    // depends on its sign (a lip sliding on the teeth: gpu_shared.h); 7: a cross term with one
    // such half, (v / U) max(v2 / U2, 0), U2 < 0 for the negative half.
    int order = 1;
    float reference = 1.f;
    int fap2 = 0;
    float reference2 = 1.f;
    std::vector<Vec3> position, normal;  // displacement (mm) and normal change
};

struct Deformed {
    std::vector<Vec3> positions, normals;
};

// The face's base-colour textures (FaceMesh::textures) back into the file: TEXCOORD_0, each
// image as it came (its own PNG or JPEG bytes; re-encoded as PNG when there are none), a sampler
// with its wrap modes, and one primitive per texture and alpha test over the same vertices and
// targets (glTF 2.0, 3.7.2: primitives may share accessors), each with its material. A masked
// primitive gets a COLOR_0 of its own whose alpha is 1: viewers multiply COLOR_0's alpha, which
// for labbra is the specular weight, into the alpha they test. `prim` is the untextured primitive
// (all the indices); what it keeps goes into `mesh` last.
int addView(tinygltf::Model& m, const void* data, size_t bytes, int target);
bool textured(const FaceMesh& face) { return !face.textures.empty() && face.texcoords.size() == face.positions.size(); }
Status addTexturedPrimitives(tinygltf::Model& m, const FaceMesh& face, tinygltf::Primitive prim, tinygltf::Mesh& mesh) {
    if (!textured(face)) {
        mesh.primitives.push_back(prim);
        return {};
    }
    const size_t n = face.positions.size();
    {
        std::vector<float> uv(2 * n);
        for (size_t i = 0; i < n; ++i) {
            uv[2 * i] = face.texcoords[i].x;
            uv[2 * i + 1] = face.texcoords[i].y;
        }
        tinygltf::Accessor a;
        a.bufferView = addView(m, uv.data(), uv.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        a.count = n;
        a.type = TINYGLTF_TYPE_VEC2;
        m.accessors.push_back(a);
        prim.attributes["TEXCOORD_0"] = int(m.accessors.size() - 1);
    }
    for (const FaceTexture& t : face.textures) {
        std::string bytes(t.encoded.begin(), t.encoded.end());
        std::string mime = t.mimeType;
        if (bytes.empty() || (mime != "image/png" && mime != "image/jpeg")) {
            Image image;
            image.width = t.width;
            image.height = t.height;
            image.rgba = t.rgba;
            auto png = encodePng(image);
            if (!png) return makeError("texture " + t.name + ": " + png.error().message);
            bytes = std::move(png.value());
            mime = "image/png";
        }
        tinygltf::Image image;
        image.name = t.name;
        image.mimeType = mime;
        image.bufferView = addView(m, bytes.data(), bytes.size(), 0);
        m.images.push_back(image);
        auto wrap = [](FaceTexture::Wrap w) {
            return w == FaceTexture::Wrap::ClampToEdge      ? TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE
                   : w == FaceTexture::Wrap::MirroredRepeat ? TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT
                                                            : TINYGLTF_TEXTURE_WRAP_REPEAT;
        };
        tinygltf::Sampler sampler;
        sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
        sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
        sampler.wrapS = wrap(t.wrapS);
        sampler.wrapT = wrap(t.wrapT);
        m.samplers.push_back(sampler);
        tinygltf::Texture texture;
        texture.source = int(m.images.size() - 1);
        texture.sampler = int(m.samplers.size() - 1);
        m.textures.push_back(texture);
    }
    // The triangles by (texture, alpha cutoff), as the raster pass groups them (their first vertex's).
    std::map<std::pair<int, float>, std::vector<uint32_t>> groups;
    std::vector<uint32_t> plain;
    for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
        const Vec4 c = face.texcoords[face.indices[t]];
        auto& into = c.z >= 0.f ? groups[{int(c.z), c.w > 0.f ? c.w : 0.f}] : plain;
        into.insert(into.end(), face.indices.begin() + long(t), face.indices.begin() + long(t) + 3);
    }
    auto addIndices = [&](const std::vector<uint32_t>& indices) {
        tinygltf::Accessor a;
        a.bufferView =
            addView(m, indices.data(), indices.size() * sizeof(uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        a.count = indices.size();
        a.type = TINYGLTF_TYPE_SCALAR;
        m.accessors.push_back(a);
        return int(m.accessors.size() - 1);
    };
    int opaqueColors = prim.attributes.count("COLOR_0") ? prim.attributes["COLOR_0"] : -1, maskedColors = -1;
    for (const auto& [key, indices] : groups) {
        tinygltf::Primitive textured = prim;
        textured.indices = addIndices(indices);
        tinygltf::Material material;
        material.name = face.textures[size_t(key.first)].name;
        material.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};
        material.pbrMetallicRoughness.metallicFactor = 0.0;
        material.pbrMetallicRoughness.roughnessFactor = 0.6;
        material.pbrMetallicRoughness.baseColorTexture.index = key.first;
        material.doubleSided = true;  // as the raster pass draws it
        if (key.second > 0.f) {
            material.alphaMode = "MASK";
            material.alphaCutoff = std::min(double(key.second), 1.0);
            if (maskedColors < 0 && opaqueColors >= 0) {
                std::vector<Vec4> colors(n);
                for (size_t i = 0; i < n; ++i)
                    colors[i] = Vec4(face.colors[i].x, face.colors[i].y, face.colors[i].z, 1.f);
                tinygltf::Accessor a;
                a.bufferView = addView(m, colors.data(), colors.size() * sizeof(Vec4), TINYGLTF_TARGET_ARRAY_BUFFER);
                a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
                a.count = n;
                a.type = TINYGLTF_TYPE_VEC4;
                m.accessors.push_back(a);
                maskedColors = int(m.accessors.size() - 1);
            }
            if (maskedColors >= 0) textured.attributes["COLOR_0"] = maskedColors;
        }
        m.materials.push_back(material);
        textured.material = int(m.materials.size() - 1);
        mesh.primitives.push_back(textured);
    }
    if (!plain.empty()) {
        prim.indices = addIndices(plain);
        mesh.primitives.push_back(prim);
    }
    return {};
}

Deformed deformed(const DeformRig& rig, const FapFrame& f) {
    Deformed d;
    deform(rig, f, d.positions, d.normals);
    return d;
}

// Appends raw bytes to the single buffer, 4-byte aligned, and makes a view of them.
int addView(tinygltf::Model& m, const void* data, size_t bytes, int target) {
    auto& buffer = m.buffers[0].data;
    while (buffer.size() % 4) buffer.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buffer.size();
    v.byteLength = bytes;
    if (target) v.target = target;
    buffer.insert(buffer.end(), static_cast<const unsigned char*>(data),
                  static_cast<const unsigned char*>(data) + bytes);
    m.bufferViews.push_back(v);
    return static_cast<int>(m.bufferViews.size() - 1);
}

int addVec3Accessor(tinygltf::Model& m, const std::vector<Vec3>& values, float scale, bool bounds) {
    std::vector<float> flat(values.size() * 3);
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (size_t i = 0; i < values.size(); ++i) {
        const glm::vec3 v = toGlm(values[i]) * scale;
        flat[3 * i] = v.x;
        flat[3 * i + 1] = v.y;
        flat[3 * i + 2] = v.z;
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
    }
    tinygltf::Accessor a;
    a.bufferView = addView(m, flat.data(), flat.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = values.size();
    a.type = TINYGLTF_TYPE_VEC3;
    if (bounds) {
        a.minValues = {lo.x, lo.y, lo.z};
        a.maxValues = {hi.x, hi.y, hi.z};
    }
    m.accessors.push_back(a);
    return static_cast<int>(m.accessors.size() - 1);
}

// A morph target's displacements (glTF 2.0 section 3.6.2.3, sparse accessors): only the vertices
// it moves are stored, by index, over an implicit zero; a zone leaves every other vertex exactly
// where it was (equation 1, W_j = 0 outside it), so nothing is rounded away. A target that moves
// most of the mesh stays dense, and one that moves nothing has neither (all zeros).
int addSparseVec3Accessor(tinygltf::Model& m, const std::vector<Vec3>& values, bool bounds) {
    std::vector<uint32_t> moved;
    for (size_t i = 0; i < values.size(); ++i)
        if (values[i].x != 0.f || values[i].y != 0.f || values[i].z != 0.f) moved.push_back(uint32_t(i));
    const bool shortIndices = values.size() <= 65536;
    const size_t indexBytes = shortIndices ? 2 : 4;
    if (moved.size() * (12 + indexBytes) >= values.size() * 12) return addVec3Accessor(m, values, 1.f, bounds);
    tinygltf::Accessor a;
    a.bufferView = -1;  // zeros, overridden by the sparse values
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = values.size();
    a.type = TINYGLTF_TYPE_VEC3;
    glm::vec3 lo(0.f), hi(0.f);  // the implicit zeros count
    if (!moved.empty()) {
        std::vector<float> flat;
        flat.reserve(moved.size() * 3);
        for (uint32_t i : moved) {
            const glm::vec3 v = toGlm(values[i]);
            flat.insert(flat.end(), {v.x, v.y, v.z});
            lo = glm::min(lo, v);
            hi = glm::max(hi, v);
        }
        std::vector<uint16_t> short16(moved.begin(), moved.end());
        a.sparse.isSparse = true;
        a.sparse.count = int(moved.size());
        // Sparse views carry no buffer target (the spec leaves it undefined for them).
        a.sparse.indices.bufferView = shortIndices ? addView(m, short16.data(), short16.size() * 2, 0)
                                                   : addView(m, moved.data(), moved.size() * 4, 0);
        a.sparse.indices.byteOffset = 0;
        a.sparse.indices.componentType =
            shortIndices ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        a.sparse.values.bufferView = addView(m, flat.data(), flat.size() * sizeof(float), 0);
        a.sparse.values.byteOffset = 0;
    }
    if (bounds) {
        a.minValues = {lo.x, lo.y, lo.z};
        a.maxValues = {hi.x, hi.y, hi.z};
    }
    m.accessors.push_back(a);
    return static_cast<int>(m.accessors.size() - 1);
}

}  // namespace

Result<GltfExportSummary> exportGltf(const Face& face, const DeformRig& rig, const GltfExportOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError(why);
    const fs::path out(o.output);
    std::error_code ec;
    const fs::path dir = out.has_parent_path() ? out.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec)) return makeError(o.output + ": directory " + dir.string() + " does not exist");

    const Deformed rest = deformed(rig, FapFrame{});
    const size_t n = rest.positions.size();

    // ---- morph targets: one per translational FAP, two per rotational one ----
    std::vector<Target> targets;
    // Each used FAP's reference value and its displacement there, kept for the cross terms below.
    std::map<int, std::pair<float, Deformed>> single;
    // And for a FAP with a target per half, its displacement at -reference.
    std::map<int, Deformed> singleNegative;
    // The channels the frames move: the FAPs, then the face's own morph targets (their weights:
    // a head driven through its blendshapes keeps them, by their own names).
    std::vector<int> channels;
    for (int fap = kFirstLowLevelFap; fap <= kFapCount; ++fap) channels.push_back(fap);
    for (size_t t = 0; t < std::min(face.morphTargets.size(), size_t(kMaxMorphTargets)); ++t)
        channels.push_back(kOwnTarget + int(t));
    auto channelName = [&](int channel) {
        return channel >= kOwnTarget ? face.morphTargets[size_t(channel - kOwnTarget)].name
                                     : std::string(fapInfo(channel).name);
    };
    for (int fap : channels) {
        float reference = 0.f;
        for (const FapFrame& f : o.frames) reference = std::max(reference, std::fabs(channelValue(f, fap)));
        if (reference == 0.f) continue;
        const bool twoSided = fap < kOwnTarget && fapInfo(fap).bidirectional;
        auto displacement = [&](float value) {
            FapFrame f;
            setChannel(f, fap, value);
            Deformed d = deformed(rig, f);
            for (size_t i = 0; i < n; ++i) {
                d.positions[i] -= rest.positions[i];
                d.normals[i] -= rest.normals[i];
            }
            return d;
        };
        const Deformed& full =
            single.emplace(fap, std::make_pair(reference, displacement(reference))).first->second.second;
        // A FAP the rig moves differently by sign: one target a half, each linear in its half.
        if (fap < kOwnTarget && rig.signDependent[size_t(fap - 1)] && twoSided) {
            Target positive{channelName(fap) + "+", fap, 5, reference, 0, 1.f, full.positions, full.normals};
            const Deformed& negative = singleNegative.emplace(fap, displacement(-reference)).first->second;
            Target negativeTarget{channelName(fap) + "-", fap, 6, reference, 0, 1.f, negative.positions,
                                  negative.normals};
            targets.push_back(std::move(positive));
            targets.push_back(std::move(negativeTarget));
            continue;
        }
        const Deformed half = displacement(0.5f * reference);
        // Linear when the half-way sample lies on the straight line through the rest shape.
        double curvature = 0;
        for (size_t i = 0; i < n; ++i)
            curvature = std::max(curvature, double(glm::length(toGlm(half.positions[i] - 0.5f * full.positions[i]))));
        Target first{channelName(fap), fap, 1, reference, 0, 1.f, {}, {}};
        if (curvature < 1e-4) {
            first.position = full.positions;
            first.normal = full.normals;
            targets.push_back(std::move(first));
            continue;
        }
        // d(w) ~ a w + b w^2 + c w^3 (w = v / U) through three samples: w = 1, 1/2 and -1 (or 1/4
        // for a one-sided FAP).
        const float third = twoSided ? -1.f : 0.25f;
        const Deformed other = displacement(third * reference);
        const double ws[3] = {1.0, 0.5, double(third)};
        double m[3][3], inv[3][3];
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) m[r][c] = std::pow(ws[r], c + 1);
        const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                // inverse = adjugate / det (cofactor of the transposed position)
                const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
                inv[r][c] = (m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]) / det;
            }
        Target second{channelName(fap) + "^2", fap, 2, reference, 0, 1.f, {}, {}};
        Target cubic{channelName(fap) + "^3", fap, 4, reference, 0, 1.f, {}, {}};
        for (Target* t : {&first, &second, &cubic}) {
            t->position.resize(n);
            t->normal.resize(n);
        }
        const Deformed* samples[3] = {&full, &half, &other};
        Target* terms[3] = {&first, &second, &cubic};
        for (size_t i = 0; i < n; ++i)
            for (int j = 0; j < 3; ++j) {
                Vec3 p(0.f), q(0.f);
                for (int s2 = 0; s2 < 3; ++s2) {
                    p += static_cast<float>(inv[j][s2]) * samples[s2]->positions[i];
                    q += static_cast<float>(inv[j][s2]) * samples[s2]->normals[i];
                }
                terms[j]->position[i] = p;
                terms[j]->normal[i] = q;
            }
        targets.push_back(std::move(first));
        targets.push_back(std::move(second));
        targets.push_back(std::move(cubic));
    }
    // Cross terms: a rotation moves what the other FAPs displaced (the jaw carries the lower lip's
    // own motion, the head everything), which no sum of single-FAP targets reproduces. Where the
    // bilinear term of a pair exceeds kCrossMm it becomes a target of its own, weight w1 w2.
    constexpr double kCrossMm = 0.1;
    constexpr size_t kMaxCrossTargets = 48;
    {
        std::vector<int> nonlinear;
        std::vector<std::pair<int, int>> all;  // a FAP, and its half (+1, -1) or 0 for all of it
        for (const Target& t : targets) {
            if (t.order == 2) nonlinear.push_back(t.fap);  // one entry per nonlinear FAP
            if (t.order == 1) all.emplace_back(t.fap, 0);
            if (t.order == 5) all.emplace_back(t.fap, 1);
            if (t.order == 6) all.emplace_back(t.fap, -1);
        }
        std::vector<std::pair<double, Target>> cross;
        for (int r : nonlinear)
            for (const auto& [k, sense] : all) {
                if (k == r || (std::find(nonlinear.begin(), nonlinear.end(), k) != nonlinear.end() && k < r)) continue;
                const auto& [ur, dr] = single.at(r);
                const auto& [reference, dPositive] = single.at(k);
                // The half's own sample: its weight is max(v / U2, 0), U2 = -U for the negative one.
                const float uk = sense < 0 ? -reference : reference;
                const Deformed& dk = sense < 0 ? singleNegative.at(k) : dPositive;
                FapFrame both;
                setChannel(both, r, ur);
                setChannel(both, k, uk);
                const Deformed db = deformed(rig, both);
                const std::string half = sense > 0 ? "+" : sense < 0 ? "-" : "";
                Target t{channelName(r) + "*" + channelName(k) + half, r, sense == 0 ? 3 : 7, ur, k, uk, {}, {}};
                t.position.resize(n);
                t.normal.resize(n);
                double largest = 0;
                for (size_t i = 0; i < n; ++i) {
                    // both - rest - (single r displacement) - (single k displacement)
                    t.position[i] = db.positions[i] - rest.positions[i] - dr.positions[i] - dk.positions[i];
                    t.normal[i] = db.normals[i] - rest.normals[i] - dr.normals[i] - dk.normals[i];
                    largest = std::max(largest, double(glm::length(toGlm(t.position[i]))));
                }
                if (largest > kCrossMm) cross.emplace_back(largest, std::move(t));
            }
        std::sort(cross.begin(), cross.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
        for (size_t c = 0; c < std::min(cross.size(), kMaxCrossTargets); ++c)
            targets.push_back(std::move(cross[c].second));
    }
    auto weightsOf = [&](const FapFrame& f) {
        std::vector<float> w(targets.size());
        for (size_t k = 0; k < targets.size(); ++k) {
            const double x = channelValue(f, targets[k].fap) / targets[k].reference;
            const int order = targets[k].order;
            w[k] = static_cast<float>(
                order == 1   ? x
                : order == 2 ? x * x
                : order == 4 ? x * x * x
                : order == 5 ? std::max(x, 0.0)
                : order == 6 ? std::max(-x, 0.0)
                : order == 7 ? x * std::max(double(channelValue(f, targets[k].fap2)) / targets[k].reference2, 0.0)
                             : x * (channelValue(f, targets[k].fap2) / targets[k].reference2));
        }
        return w;
    };

    // ---- how well the morph animation reproduces the engine (every frame up to 1000, else a
    // regular sample of 1000) ----
    GltfExportSummary summary;
    const size_t stride = std::max<size_t>(1, o.frames.size() / 1000);
    for (size_t fi = 0; fi < o.frames.size(); fi += stride) {
        const Deformed engine = deformed(rig, o.frames[fi]);
        const std::vector<float> w = weightsOf(o.frames[fi]);
        for (size_t i = 0; i < n; ++i) {
            Vec3 p = rest.positions[i];
            for (size_t k = 0; k < targets.size(); ++k)
                if (w[k] != 0.f) p += w[k] * targets[k].position[i];
            summary.maxErrorMm = std::max(summary.maxErrorMm, double(glm::length(toGlm(p - engine.positions[i]))));
        }
    }

    // ---- the model ----
    tinygltf::Model m;
    m.asset.version = "2.0";
    m.asset.generator = "labbra (MPEG-4 talking head)";
    m.buffers.resize(1);
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.attributes["POSITION"] = addVec3Accessor(m, rest.positions, 1.f, true);
    prim.attributes["NORMAL"] = addVec3Accessor(m, rest.normals, 1.f, false);
    // COLOR_0: linear albedo, alpha = the specular weight (ignored by viewers: the material is
    // opaque); _DETAILS: the per-fragment detail field of face.h (hairline, brows, nostrils).
    auto addVec4 = [&](const std::vector<Vec4>& values, Vec4 fallback) {
        std::vector<Vec4> v(n, fallback);
        for (size_t i = 0; i < std::min(n, values.size()); ++i) v[i] = values[i];
        tinygltf::Accessor a;
        a.bufferView = addView(m, v.data(), v.size() * sizeof(Vec4), TINYGLTF_TARGET_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        a.count = v.size();
        a.type = TINYGLTF_TYPE_VEC4;
        m.accessors.push_back(a);
        return static_cast<int>(m.accessors.size() - 1);
    };
    prim.attributes["COLOR_0"] = addVec4(face.mesh.colors, Vec4(0.8f, 0.6f, 0.5f, 0.3f));
    prim.attributes["_DETAILS"] = addVec4(face.mesh.details, Vec4(-100.f, 0.f, 10.f, 0.f));
    // _SURFACE: face.h's material and pattern coordinates (vermilion, eyelash strands, hair
    // shells, eyes), drawn by labbra's own shaders and web player.
    if (!face.mesh.surface.empty()) prim.attributes["_SURFACE"] = addVec4(face.mesh.surface, kSurfaceDefault);
    if (!textured(face.mesh)) {  // else one index list per material (addTexturedPrimitives)
        tinygltf::Accessor a;
        a.bufferView = addView(m, face.mesh.indices.data(), face.mesh.indices.size() * sizeof(uint32_t),
                               TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        a.count = face.mesh.indices.size();
        a.type = TINYGLTF_TYPE_SCALAR;
        m.accessors.push_back(a);
        prim.indices = static_cast<int>(m.accessors.size() - 1);
    }
    std::vector<tinygltf::Value> names;
    for (const Target& t : targets) {
        std::map<std::string, int> attributes;
        attributes["POSITION"] = addSparseVec3Accessor(m, t.position, true);
        attributes["NORMAL"] = addSparseVec3Accessor(m, t.normal, false);
        prim.targets.push_back(attributes);
        names.emplace_back(t.name);
        summary.targetNames.push_back(t.name);
    }
    tinygltf::Material material;
    material.name = "skin";
    material.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 0.55;
    m.materials.push_back(material);
    prim.material = 0;
    tinygltf::Mesh mesh;
    mesh.name = o.name;
    if (auto st = addTexturedPrimitives(m, face.mesh, prim, mesh); !st) return st.error();
    mesh.weights.assign(targets.size(), 0.0);
    if (!names.empty()) {
        tinygltf::Value::Object extras;
        extras["targetNames"] = tinygltf::Value(names);  // the names Blender and three.js show
        mesh.extras = tinygltf::Value(extras);
    }
    m.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = o.name;
    node.mesh = 0;
    node.scale = {kMetresPerMm, kMetresPerMm, kMetresPerMm};
    m.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.nodes = {0};
    m.scenes.push_back(scene);
    m.defaultScene = 0;

    if (!o.frames.empty() && !targets.empty()) {
        std::vector<float> times(o.frames.size());
        std::vector<float> weights;
        weights.reserve(o.frames.size() * targets.size());
        for (size_t f = 0; f < o.frames.size(); ++f) {
            times[f] = static_cast<float>(double(f) / o.fps);
            const std::vector<float> w = weightsOf(o.frames[f]);
            weights.insert(weights.end(), w.begin(), w.end());
        }
        tinygltf::Accessor in;
        in.bufferView = addView(m, times.data(), times.size() * sizeof(float), 0);
        in.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        in.count = times.size();
        in.type = TINYGLTF_TYPE_SCALAR;
        in.minValues = {times.front()};
        in.maxValues = {times.back()};
        m.accessors.push_back(in);
        tinygltf::Accessor outW;
        outW.bufferView = addView(m, weights.data(), weights.size() * sizeof(float), 0);
        outW.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        outW.count = weights.size();
        outW.type = TINYGLTF_TYPE_SCALAR;
        m.accessors.push_back(outW);
        tinygltf::AnimationSampler sampler;
        sampler.input = static_cast<int>(m.accessors.size() - 2);
        sampler.output = static_cast<int>(m.accessors.size() - 1);
        sampler.interpolation = "LINEAR";
        tinygltf::AnimationChannel channel;
        channel.sampler = 0;
        channel.target_node = 0;
        channel.target_path = "weights";
        tinygltf::Animation animation;
        animation.name = "speech";
        animation.samplers.push_back(sampler);
        animation.channels.push_back(channel);
        m.animations.push_back(animation);
    }

    // ---- written atomically ----
    if (auto st = writeGlbAtomically(m, o.output, true); !st) return st.error();
    if (!o.descriptionOutput.empty()) {
        // The description carries the face's zones too, so importing it back gives the same rig.
        auto description = nlohmann::json::parse(writeFaceDescription(face.description));
        description["zones"] = nlohmann::json::parse(writeZoneSet(face.zones, face.name));
        // And its measured motions (parseMeasuredMotions), only where they move a vertex.
        if (!face.measuredMotions.empty()) {
            nlohmann::json motions = nlohmann::json::array();
            for (const MeasuredFapMotion& motion : face.measuredMotions) {
                nlohmann::json jm;
                jm["fap"] = motion.fapNumber;
                jm["shape"] = motion.shape;
                std::vector<uint32_t> vertices;
                std::vector<float> values;
                for (size_t v = 0; v < motion.perMm.size(); ++v)
                    if (motion.perMm[v].x != 0.f || motion.perMm[v].y != 0.f || motion.perMm[v].z != 0.f) {
                        vertices.push_back(uint32_t(v));
                        values.insert(values.end(), {motion.perMm[v].x, motion.perMm[v].y, motion.perMm[v].z});
                    }
                jm["vertices"] = vertices;
                jm["mm_per_mm"] = values;
                motions.push_back(std::move(jm));
            }
            description["measured_motions"] = std::move(motions);
        }
        if (auto st = writeFileAtomically(o.descriptionOutput, description.dump(1) + "\n"); !st) return st.error();
    }
    summary.morphTargets = static_cast<int>(targets.size());
    summary.frames = static_cast<int>(o.frames.size());
    summary.vertices = static_cast<int>(n);
    summary.bytes = static_cast<size_t>(fs::file_size(out, ec));
    return summary;
}

}  // namespace labbra
