// The one place where the public value types (labbra/util/vec.h) meet GLM, which the library uses for
// its own geometry. The conversions copy floats and do no arithmetic, so moving between the two
// never changes a bit of the CPU reference deformer's results.
#pragma once

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "labbra/util/vec.h"

namespace labbra {

inline glm::vec3 toGlm(Vec3 v) { return {v.x, v.y, v.z}; }
inline glm::vec4 toGlm(Vec4 v) { return {v.x, v.y, v.z, v.w}; }
inline Vec3 toVec3(const glm::vec3& v) { return {v.x, v.y, v.z}; }
inline Vec4 toVec4(const glm::vec4& v) { return {v.x, v.y, v.z, v.w}; }

}  // namespace labbra
