// Offscreen Vulkan rendering of a deformed face: the deformation in compute shaders and the
// raster pass. Vulkan types stay inside the library: this header is the whole API; the host-device
// interop arrives in vulkan_interop.h.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "labbra/util/vec.h"

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/util/image.h"
#include "labbra/util/result.h"

namespace labbra {

enum class View : uint8_t { Front, Profile, ThreeQuarter };
std::string_view toString(View view);
std::optional<View> parseView(std::string_view text);

struct RenderOptions {
    int width = 512;  // pixels
    int height = 512;
    // Anti-aliasing. Supersampling renders at supersample x the size and filters in linear light:
    // 2 and 4 by a box filter on the device (linear blits of the sRGB target, halving each time),
    // 3 by a box filter on the CPU, 1.5 by one linear blit on the device (each pixel a bilinear
    // mean of the 2x2 target pixels around its centre; a device that cannot blit gets 2 on the
    // CPU instead). Deterministic either way. 1.5 is the default: on lavapipe it costs about half
    // of 2 per pixel, and over a spoken sentence the mouth keeps SSIM 0.995 against 2
    // (docs/rendering.md).
    // MSAA is available too, but lavapipe 22.3 leaves sample-sized cracks along some shared
    // edges of thin triangles, so it is off by default.
    int samples = 1;           // MSAA sample count: 1, 2, 4 or 8
    float supersample = 1.5f;  // 1, 1.5, 2, 3 or 4
    View view = View::Front;
    Vec3 background{0.86f, 0.88f, 0.9f};  // linear RGB
    float zoom = 1.f;                     // 1 frames the whole head; 4 frames the mouth
    Vec3 lookAtMm{0.f, -12.f, 40.f};      // the point the camera looks at, default head's frame (mm)
    // Lights (face frame, toward the light): a warm key and a cool fill; intensities scale them.
    Vec3 keyLightDirection{-0.55f, 0.55f, 0.75f};
    float keyLightIntensity = 1.f;
    Vec3 fillLightDirection{0.7f, 0.05f, 0.55f};
    float fillLightIntensity = 1.f;
    // The key light's cast shadows, soft (a shadow map: the nose's on the cheek, the brows' and
    // lids' on the eyes, the upper lip's into the mouth, the jaw's on the neck): 0 none, 1 the
    // key wholly blocked; 0.85 leaves what a studio's walls bounce. Off by default: on lavapipe
    // a frame takes 1.65x the time with them (benchmarks/results); stills and close-ups
    // are where they pay.
    float shadowStrength = 0.f;
    bool isValid(std::string* why) const;
};

// The camera of a view (the default head's frame, mm, y up), taken onto a face by its framing:
// the renderer's, for a host that draws the face itself the same way (the web player does).
struct CameraPose {
    Vec3 eyeMm{0.f};
    Vec3 targetMm{0.f};
    float fovYRad = 0.f;  // vertical field of view
};
CameraPose cameraPose(View view, float zoom, Vec3 lookAtMm, const FaceFraming& framing = {});

struct RendererOptions {
    // Enable VK_LAYER_KHRONOS_validation with synchronization validation; messages are
    // collected (see Renderer::validationMessages), never printed.
    bool validation = false;
    // Substring of the device name to prefer (e.g. "llvmpipe"); empty = first device.
    std::string preferredDevice;
};

struct RenderSummary {
    std::string deviceName;
    double gpuMilliseconds = 0.0;  // submit to fence, this frame
};

// Owns a headless Vulkan instance and device. Not thread-safe: one thread drives it.
class Renderer {
public:
    static Result<std::unique_ptr<Renderer>> create(const RendererOptions& options = {});
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Uploads the static part of a face (topology, colours). Positions come per frame.
    Status setMesh(const FaceMesh& mesh);
    // Where the face stands (framingOf): every view is framed on it. Identity until set.
    void setFraming(const FaceFraming& framing);
    // Renders one frame from deformed positions and normals (one per mesh vertex).
    Result<Image> render(std::span<const Vec3> positions, std::span<const Vec3> normals, const RenderOptions& options,
                         RenderSummary* summary = nullptr);

    // GPU deformation. Uploads the flat rig once (its vertex count must match the mesh); then per
    // frame only the FAP values and rotation matrices travel. Compute shaders run equations (1)
    // and (2), the rotations and the normals, and write the buffer the raster pass reads as its
    // vertex buffer: no CPU round trip.
    Status setRig(const DeformRig& rig);
    Result<Image> renderFrame(const FapFrame& frame, const RenderOptions& options, RenderSummary* summary = nullptr);
    // Many frames: up to 8 are recorded into one command buffer (deform, raster, copy each) and
    // submitted together, which saves a submit-and-wait per frame. Images in frame order.
    Result<std::vector<Image>> renderFrames(std::span<const FapFrame> frames, const RenderOptions& options,
                                            RenderSummary* summary = nullptr);
    // Many frames, each seen from several views (side by side, a front and a profile for a
    // reader): the deformation runs once a frame for all of the views that share a size,
    // anti-aliasing and shadows; any other view is drawn in turn with a deformation of its own.
    // Images frame by frame, each frame's views in the order given: image f * views.size() + v.
    Result<std::vector<Image>> renderFrameViews(std::span<const FapFrame> frames, std::span<const RenderOptions> views,
                                                RenderSummary* summary = nullptr);
    // Runs only the compute pass; the result stays on the GPU (a host that draws the face itself
    // binds the vertex buffer). Waits for completion.
    Status runDeformation(const FapFrame& frame);
    // Runs only the compute pass and reads positions and normals back (for checking against the
    // CPU reference, which must agree bit for bit on lavapipe).
    Status deformOnGpu(const FapFrame& frame, std::vector<Vec3>& positions, std::vector<Vec3>& normals);

    std::string deviceName() const;
    // Validation and synchronization-validation messages received since creation.
    std::vector<std::string> validationMessages() const;

    struct Impl;  // opaque: holds the Vulkan objects

private:
    Renderer();
    static std::unique_ptr<Renderer> createEmpty();
    friend Result<std::unique_ptr<Renderer>> createRendererOnHostDevice(const struct HostVulkanDevice&);
    friend struct DeformedVertexBuffer deformedVertexBuffer(const Renderer&);
    // The library's own way in (engine/src/gpu/renderer_impl.h), e.g. for the benchmarks' dense
    // morph-target baseline.
    friend struct RendererAccess;
    std::unique_ptr<Impl> impl_;
};

}  // namespace labbra
