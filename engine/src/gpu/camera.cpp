#include "gpu/camera.h"

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "util/glm_bridge.h"

namespace labbra {

std::string_view toString(View view) {
    switch (view) {
        case View::Front: return "front";
        case View::Profile: return "profile";
        case View::ThreeQuarter: return "three-quarter";
    }
    return "?";
}

std::optional<View> parseView(std::string_view text) {
    if (text == "front") return View::Front;
    if (text == "profile") return View::Profile;
    if (text == "three-quarter" || text == "threequarter" || text == "3q") return View::ThreeQuarter;
    return std::nullopt;
}

CameraPose cameraPose(View view, float zoom, Vec3 target, const FaceFraming& framing) {
    // A portrait lens: ~16 degrees vertical field of view, 1.15 m from the face; zoom narrows it.
    Vec3 eye;
    const float distance = 1150.f;
    switch (view) {
        case View::Front: eye = target + Vec3(0.f, 10.f, distance); break;
        case View::Profile: eye = target + Vec3(-distance, 10.f, 0.f); break;
        case View::ThreeQuarter: eye = target + Vec3(-distance * 0.62f, 60.f, distance * 0.78f); break;
    }
    const float fov = 2.f * std::atan(std::tan(glm::radians(8.f)) / zoom);
    // Another face: the same shot of it, the camera moved and scaled with its frame.
    if (!framing.isIdentity()) return {framing.apply(eye), framing.apply(target), fov};
    return {eye, target, fov};
}

namespace gpu {

CameraSetup makeCamera(View view, float aspect, float zoom, Vec3 target, const FaceFraming& framing) {
    const CameraPose pose = cameraPose(view, zoom, target, framing);
    const glm::mat4 viewM = glm::lookAt(toGlm(pose.eyeMm), toGlm(pose.targetMm), glm::vec3(0, 1, 0));
    glm::mat4 proj = framing.isIdentity()
                         ? glm::perspective(pose.fovYRad, aspect, 200.f, 3000.f)
                         : glm::perspective(pose.fovYRad, aspect, 200.f * framing.scale, 3000.f * framing.scale);
    const glm::vec3 eye = toGlm(pose.eyeMm);
    proj[1][1] *= -1.f;  // Vulkan clip space: y down
    return {proj * viewM, eye};
}

}  // namespace gpu
}  // namespace labbra
