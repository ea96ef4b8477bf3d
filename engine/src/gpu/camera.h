// The renderer's camera: cameraPose (public, labbra/gpu/render.h) places it; this turns a pose
// into the matrix the raster pass pushes.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "labbra/gpu/render.h"

namespace labbra::gpu {

struct CameraSetup {
    glm::mat4 viewProjection;  // face frame (mm) to Vulkan clip space
    glm::vec3 eye;             // mm
};

// `aspect` is width / height of the target.
CameraSetup makeCamera(View view, float aspect, float zoom, Vec3 target, const FaceFraming& framing = {});

}  // namespace labbra::gpu
