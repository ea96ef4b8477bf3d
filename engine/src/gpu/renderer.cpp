// Headless Vulkan raster pass: MSAA colour + depth, resolve, readback.
#include "labbra/gpu/render.h"
#include "labbra/gpu/vulkan_interop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <optional>

#include <vulkan/vulkan.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>

#include "deform_comp_spv.h"
#include "face_frag_spv.h"
#include "face_normals_comp_spv.h"
#include "face_vert_spv.h"
#include "morph_comp_spv.h"
#include "normals_comp_spv.h"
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

bool RenderOptions::isValid(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (width < 16 || height < 16 || width > 8192 || height > 8192)
        return fail("size must be between 16x16 and 8192x8192, got " + std::to_string(width) + "x" +
                    std::to_string(height));
    if (samples != 1 && samples != 2 && samples != 4 && samples != 8) return fail("samples must be 1, 2, 4 or 8");
    if (!(zoom >= 0.25f && zoom <= 50.f)) return fail("zoom must be in [0.25, 50]");
    if (supersample < 1 || supersample > 4) return fail("supersample must be 1, 2, 3 or 4");
    for (Vec3 d : {keyLightDirection, fillLightDirection})
        if (!(std::fabs(d.x) + std::fabs(d.y) + std::fabs(d.z) > 1e-3f))
            return fail("light directions must be non-zero");
    if (!(keyLightIntensity >= 0.f && keyLightIntensity <= 10.f && fillLightIntensity >= 0.f &&
          fillLightIntensity <= 10.f))
        return fail("light intensities must be in [0, 10]");
    if (width * supersample > 8192 || height * supersample > 8192) return fail("size x supersample exceeds 8192");
    return true;
}

namespace {

std::string vkErr(const char* what, VkResult r) {
    return std::string(what) + " failed (VkResult " + std::to_string(static_cast<int>(r)) + ")";
}

#define LABBRA_VK(call, what)                                    \
    do {                                                         \
        VkResult r_ = (call);                                    \
        if (r_ != VK_SUCCESS) return makeError(vkErr(what, r_)); \
    } while (0)

struct Buffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    void* mapped = nullptr;
};

struct ImageRes {
    VkImage image = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
};

}  // namespace

struct Renderer::Impl {
    VkInstance instance = VK_NULL_HANDLE;
    bool ownsDevice = true;  // false when the host lent its instance and device
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    uint32_t queueFamily = 0;
    VkQueue queue = VK_NULL_HANDLE;
    VkCommandPool commandPool = VK_NULL_HANDLE;
    VkCommandBuffer commandBuffer = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    VkPhysicalDeviceMemoryProperties memoryProperties{};
    std::string deviceName;

    mutable std::mutex messageMutex;
    std::vector<std::string> messages;

    // Mesh.
    Buffer vertexBuffer;  // interleaved position + normal, host visible, rewritten per frame
    Buffer colorBuffer;
    Buffer indexBuffer;
    uint32_t vertexCount = 0;
    uint32_t indexCount = 0;

    // Target (recreated when size or samples change).
    int width = 0, height = 0, samples = 0;
    ImageRes color, depth, resolve;
    Buffer readback;
    VkRenderPass renderPass = VK_NULL_HANDLE;
    VkFramebuffer framebuffer = VK_NULL_HANDLE;
    VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkShaderModule vert = VK_NULL_HANDLE, frag = VK_NULL_HANDLE;

    // GPU deformation (compute): the flat rig, the per-frame data, two pipelines.
    VkShaderModule deformModule = VK_NULL_HANDLE, normalsModule = VK_NULL_HANDLE, faceNormalsModule = VK_NULL_HANDLE;
    VkDescriptorSetLayout computeSetLayout = VK_NULL_HANDLE;
    VkPipelineLayout computeLayout = VK_NULL_HANDLE;
    VkPipeline deformPipeline = VK_NULL_HANDLE, normalsPipeline = VK_NULL_HANDLE, faceNormalsPipeline = VK_NULL_HANDLE;
    VkDescriptorPool descriptorPool = VK_NULL_HANDLE;
    VkDescriptorSet computeSet = VK_NULL_HANDLE;
    Buffer rest, translationOffsets, translations, rotationOffsets, rotations, frameData, triangles, adjacencyOffsets,
        adjacentTriangles, faceNormals;
    uint32_t rigTriangleCount = 0;
    DeformRig rigChannels;  // only the rotation channel definitions (for makeFrameData)
    VkShaderModule morphModule = VK_NULL_HANDLE;
    VkPipeline morphPipeline = VK_NULL_HANDLE;
    VkDescriptorSet morphSet = VK_NULL_HANDLE;
    Buffer morphDeltas;
    uint32_t rigVertexCount = 0;

    static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                    VkDebugUtilsMessageTypeFlagsEXT,
                                                    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
        if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
        auto* self = static_cast<Impl*>(user);
        std::lock_guard lock(self->messageMutex);
        self->messages.emplace_back(data && data->pMessage ? data->pMessage : "(no message)");
        return VK_FALSE;
    }

    std::optional<uint32_t> memoryType(uint32_t bits, VkMemoryPropertyFlags flags) const {
        for (uint32_t i = 0; i < memoryProperties.memoryTypeCount; ++i)
            if ((bits & (1u << i)) && (memoryProperties.memoryTypes[i].propertyFlags & flags) == flags) return i;
        return std::nullopt;
    }

    Status createBuffer(Buffer& b, VkDeviceSize size, VkBufferUsageFlags usage) {
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = std::max<VkDeviceSize>(size, 16);
        info.usage = usage;
        info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
        LABBRA_VK(vkCreateBuffer(device, &info, nullptr, &b.buffer), "vkCreateBuffer");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, b.buffer, &req);
        auto type =
            memoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        if (!type) return makeError("no host-visible coherent memory type");
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = *type;
        LABBRA_VK(vkAllocateMemory(device, &alloc, nullptr, &b.memory), "vkAllocateMemory");
        LABBRA_VK(vkBindBufferMemory(device, b.buffer, b.memory, 0), "vkBindBufferMemory");
        LABBRA_VK(vkMapMemory(device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "vkMapMemory");
        b.size = info.size;
        return {};
    }
    void destroyBuffer(Buffer& b) {
        if (b.buffer) vkDestroyBuffer(device, b.buffer, nullptr);
        if (b.memory) vkFreeMemory(device, b.memory, nullptr);
        b = {};
    }

    Status createImage(ImageRes& img, VkFormat format, VkImageUsageFlags usage, VkSampleCountFlagBits samplesBits,
                       VkImageAspectFlags aspect) {
        VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
        info.imageType = VK_IMAGE_TYPE_2D;
        info.format = format;
        info.extent = {static_cast<uint32_t>(width), static_cast<uint32_t>(height), 1};
        info.mipLevels = 1;
        info.arrayLayers = 1;
        info.samples = samplesBits;
        info.tiling = VK_IMAGE_TILING_OPTIMAL;
        info.usage = usage;
        info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        LABBRA_VK(vkCreateImage(device, &info, nullptr, &img.image), "vkCreateImage");
        VkMemoryRequirements req;
        vkGetImageMemoryRequirements(device, img.image, &req);
        auto type = memoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        if (!type) type = memoryType(req.memoryTypeBits, 0);
        if (!type) return makeError("no memory type for an image");
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = *type;
        LABBRA_VK(vkAllocateMemory(device, &alloc, nullptr, &img.memory), "vkAllocateMemory");
        LABBRA_VK(vkBindImageMemory(device, img.image, img.memory, 0), "vkBindImageMemory");
        VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        view.image = img.image;
        view.viewType = VK_IMAGE_VIEW_TYPE_2D;
        view.format = format;
        view.subresourceRange = {aspect, 0, 1, 0, 1};
        LABBRA_VK(vkCreateImageView(device, &view, nullptr, &img.view), "vkCreateImageView");
        return {};
    }
    void destroyImage(ImageRes& img) {
        if (img.view) vkDestroyImageView(device, img.view, nullptr);
        if (img.image) vkDestroyImage(device, img.image, nullptr);
        if (img.memory) vkFreeMemory(device, img.memory, nullptr);
        img = {};
    }

    void destroyTarget() {
        if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
        if (framebuffer) vkDestroyFramebuffer(device, framebuffer, nullptr);
        if (renderPass) vkDestroyRenderPass(device, renderPass, nullptr);
        pipeline = VK_NULL_HANDLE;
        framebuffer = VK_NULL_HANDLE;
        renderPass = VK_NULL_HANDLE;
        destroyImage(color);
        destroyImage(depth);
        destroyImage(resolve);
        destroyBuffer(readback);
        width = height = samples = 0;
    }

    Status createTarget(int w, int h, int s) {
        destroyTarget();
        width = w;
        height = h;
        samples = s;
        const auto sampleBits = static_cast<VkSampleCountFlagBits>(s);
        const VkFormat colorFormat = VK_FORMAT_R8G8B8A8_SRGB;
        const VkFormat depthFormat = VK_FORMAT_D32_SFLOAT;
        const bool msaa = s > 1;
        if (msaa) {
            if (auto st = createImage(color, colorFormat,
                                      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT,
                                      sampleBits, VK_IMAGE_ASPECT_COLOR_BIT);
                !st)
                return st;
        }
        if (auto st =
                createImage(resolve, colorFormat, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                            VK_SAMPLE_COUNT_1_BIT, VK_IMAGE_ASPECT_COLOR_BIT);
            !st)
            return st;
        if (auto st = createImage(depth, depthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, sampleBits,
                                  VK_IMAGE_ASPECT_DEPTH_BIT);
            !st)
            return st;
        // Room for a batch of frames, within 64 MiB (at least one frame).
        const VkDeviceSize frameBytes = static_cast<VkDeviceSize>(w) * h * 4;
        readbackSlots = static_cast<uint32_t>(std::clamp<VkDeviceSize>((64u << 20) / frameBytes, 1, kMaxBatch));
        if (auto st = createBuffer(readback, frameBytes * readbackSlots, VK_BUFFER_USAGE_TRANSFER_DST_BIT); !st)
            return st;

        VkAttachmentDescription att[3]{};
        // 0: colour (MSAA or the single-sample target), 1: depth, 2: resolve (MSAA only).
        att[0].format = colorFormat;
        att[0].samples = sampleBits;
        att[0].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
        att[0].storeOp = msaa ? VK_ATTACHMENT_STORE_OP_DONT_CARE : VK_ATTACHMENT_STORE_OP_STORE;
        att[0].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
        att[0].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        att[0].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        att[0].finalLayout = msaa ? VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        att[1].format = depthFormat;
        att[1].samples = sampleBits;
        att[1].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
        att[1].storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        att[1].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
        att[1].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        att[1].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        att[1].finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
        att[2].format = colorFormat;
        att[2].samples = VK_SAMPLE_COUNT_1_BIT;
        att[2].loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
        att[2].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
        att[2].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
        att[2].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        att[2].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        att[2].finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        VkAttachmentReference colorRef{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
        VkAttachmentReference depthRef{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
        VkAttachmentReference resolveRef{2, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
        VkSubpassDescription subpass{};
        subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
        subpass.colorAttachmentCount = 1;
        subpass.pColorAttachments = &colorRef;
        subpass.pDepthStencilAttachment = &depthRef;
        subpass.pResolveAttachments = msaa ? &resolveRef : nullptr;
        VkSubpassDependency deps[2]{};
        deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
        deps[0].dstSubpass = 0;
        deps[0].srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                               VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
        deps[0].srcAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT |
                                VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
        deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                               VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
        deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_COLOR_ATTACHMENT_READ_BIT |
                                VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
                                VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT;
        deps[1].srcSubpass = 0;
        deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
        deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
        deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
        deps[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
        deps[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
        VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
        rp.attachmentCount = msaa ? 3 : 2;
        rp.pAttachments = att;
        rp.subpassCount = 1;
        rp.pSubpasses = &subpass;
        rp.dependencyCount = 2;
        rp.pDependencies = deps;
        LABBRA_VK(vkCreateRenderPass(device, &rp, nullptr, &renderPass), "vkCreateRenderPass");
        VkImageView views[3] = {msaa ? color.view : resolve.view, depth.view, resolve.view};
        VkFramebufferCreateInfo fb{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
        fb.renderPass = renderPass;
        fb.attachmentCount = msaa ? 3 : 2;
        fb.pAttachments = views;
        fb.width = static_cast<uint32_t>(w);
        fb.height = static_cast<uint32_t>(h);
        fb.layers = 1;
        LABBRA_VK(vkCreateFramebuffer(device, &fb, nullptr, &framebuffer), "vkCreateFramebuffer");
        return createPipeline(sampleBits);
    }

    Status createPipeline(VkSampleCountFlagBits sampleBits) {
        VkPipelineShaderStageCreateInfo stages[2]{};
        stages[0].sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
        stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
        stages[0].module = vert;
        stages[0].pName = "main";
        stages[1] = stages[0];
        stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
        stages[1].module = frag;
        VkVertexInputBindingDescription bindings[2] = {{0, 24, VK_VERTEX_INPUT_RATE_VERTEX},
                                                       {1, 32, VK_VERTEX_INPUT_RATE_VERTEX}};
        VkVertexInputAttributeDescription attrs[4] = {{0, 0, VK_FORMAT_R32G32B32_SFLOAT, 0},
                                                      {1, 0, VK_FORMAT_R32G32B32_SFLOAT, 12},
                                                      {2, 1, VK_FORMAT_R32G32B32A32_SFLOAT, 0},
                                                      {3, 1, VK_FORMAT_R32G32B32A32_SFLOAT, 16}};
        VkPipelineVertexInputStateCreateInfo vi{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
        vi.vertexBindingDescriptionCount = 2;
        vi.pVertexBindingDescriptions = bindings;
        vi.vertexAttributeDescriptionCount = 4;
        vi.pVertexAttributeDescriptions = attrs;
        VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
        ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
        VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
        vp.viewportCount = 1;
        vp.scissorCount = 1;
        VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
        rs.polygonMode = VK_POLYGON_MODE_FILL;
        // No culling: the inner lips and the cavity are seen from inside through the mouth.
        rs.cullMode = VK_CULL_MODE_NONE;
        rs.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
        rs.lineWidth = 1.f;
        VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
        ms.rasterizationSamples = sampleBits;
        VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
        ds.depthTestEnable = VK_TRUE;
        ds.depthWriteEnable = VK_TRUE;
        ds.depthCompareOp = VK_COMPARE_OP_LESS;
        VkPipelineColorBlendAttachmentState cba{};
        cba.colorWriteMask =
            VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
        VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
        cb.attachmentCount = 1;
        cb.pAttachments = &cba;
        VkDynamicState dyn[2] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
        VkPipelineDynamicStateCreateInfo dy{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
        dy.dynamicStateCount = 2;
        dy.pDynamicStates = dyn;
        VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
        info.stageCount = 2;
        info.pStages = stages;
        info.pVertexInputState = &vi;
        info.pInputAssemblyState = &ia;
        info.pViewportState = &vp;
        info.pRasterizationState = &rs;
        info.pMultisampleState = &ms;
        info.pDepthStencilState = &ds;
        info.pColorBlendState = &cb;
        info.pDynamicState = &dy;
        info.layout = pipelineLayout;
        info.renderPass = renderPass;
        LABBRA_VK(vkCreateGraphicsPipelines(device, VK_NULL_HANDLE, 1, &info, nullptr, &pipeline),
                  "vkCreateGraphicsPipelines");
        return {};
    }

    Status init(const RendererOptions& options) {
        VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
        app.pApplicationName = "labbra";
        app.pEngineName = "labbra";
        app.apiVersion = VK_API_VERSION_1_2;
        std::vector<const char*> layers, extensions;
        VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
        VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = enables;
        VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
        dbg.messageSeverity =
            VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
        dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                          VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
        dbg.pfnUserCallback = &Impl::onMessage;
        dbg.pUserData = this;
        VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
        ici.pApplicationInfo = &app;
        if (options.validation) {
            uint32_t count = 0;
            vkEnumerateInstanceLayerProperties(&count, nullptr);
            std::vector<VkLayerProperties> props(count);
            vkEnumerateInstanceLayerProperties(&count, props.data());
            const bool found = std::any_of(props.begin(), props.end(), [](const VkLayerProperties& p) {
                return std::strcmp(p.layerName, "VK_LAYER_KHRONOS_validation") == 0;
            });
            if (!found)
                return makeError(
                    "Vulkan validation requested but VK_LAYER_KHRONOS_validation is not installed "
                    "(Debian: apt-get install vulkan-validationlayers)");
            layers.push_back("VK_LAYER_KHRONOS_validation");
            extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
            features.pNext = &dbg;
            ici.pNext = &features;
        }
        ici.enabledLayerCount = static_cast<uint32_t>(layers.size());
        ici.ppEnabledLayerNames = layers.data();
        ici.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
        ici.ppEnabledExtensionNames = extensions.data();
        VkResult r = vkCreateInstance(&ici, nullptr, &instance);
        if (r != VK_SUCCESS)
            return makeError(vkErr("vkCreateInstance", r) +
                             ": no Vulkan driver found. Install Mesa's software driver lavapipe "
                             "(Debian: apt-get install mesa-vulkan-drivers libvulkan1)");
        if (options.validation) {
            auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
            if (!create) return makeError("vkCreateDebugUtilsMessengerEXT unavailable");
            LABBRA_VK(create(instance, &dbg, nullptr, &messenger), "vkCreateDebugUtilsMessengerEXT");
        }
        uint32_t count = 0;
        vkEnumeratePhysicalDevices(instance, &count, nullptr);
        if (count == 0)
            return makeError(
                "no Vulkan device found. Install Mesa's software driver lavapipe "
                "(Debian: apt-get install mesa-vulkan-drivers)");
        std::vector<VkPhysicalDevice> devices(count);
        vkEnumeratePhysicalDevices(instance, &count, devices.data());
        physical = devices[0];
        for (VkPhysicalDevice d : devices) {
            VkPhysicalDeviceProperties p;
            vkGetPhysicalDeviceProperties(d, &p);
            if (!options.preferredDevice.empty() &&
                std::string(p.deviceName).find(options.preferredDevice) != std::string::npos) {
                physical = d;
                break;
            }
        }
        VkPhysicalDeviceProperties props;
        vkGetPhysicalDeviceProperties(physical, &props);
        deviceName = props.deviceName;
        minStorageAlignment = std::max<VkDeviceSize>(16, props.limits.minStorageBufferOffsetAlignment);
        vkGetPhysicalDeviceMemoryProperties(physical, &memoryProperties);
        uint32_t qcount = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(physical, &qcount, nullptr);
        std::vector<VkQueueFamilyProperties> qprops(qcount);
        vkGetPhysicalDeviceQueueFamilyProperties(physical, &qcount, qprops.data());
        bool foundQueue = false;
        for (uint32_t i = 0; i < qcount; ++i)
            if ((qprops[i].queueFlags & (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) ==
                (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) {
                queueFamily = i;
                foundQueue = true;
                break;
            }
        if (!foundQueue) return makeError("the Vulkan device " + deviceName + " has no graphics+compute queue");
        const float priority = 1.f;
        VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
        qci.queueFamilyIndex = queueFamily;
        qci.queueCount = 1;
        qci.pQueuePriorities = &priority;
        VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
        dci.queueCreateInfoCount = 1;
        dci.pQueueCreateInfos = &qci;
        LABBRA_VK(vkCreateDevice(physical, &dci, nullptr, &device), "vkCreateDevice");
        vkGetDeviceQueue(device, queueFamily, 0, &queue);
        return initOnDevice();
    }

    // Everything after the device exists: command pool, fence, shaders, pipelines.
    Status initOnDevice() {
        VkCommandPoolCreateInfo cp{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        cp.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
        cp.queueFamilyIndex = queueFamily;
        LABBRA_VK(vkCreateCommandPool(device, &cp, nullptr, &commandPool), "vkCreateCommandPool");
        VkCommandBufferAllocateInfo cba{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        cba.commandPool = commandPool;
        cba.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
        cba.commandBufferCount = 1;
        LABBRA_VK(vkAllocateCommandBuffers(device, &cba, &commandBuffer), "vkAllocateCommandBuffers");
        VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
        LABBRA_VK(vkCreateFence(device, &fci, nullptr, &fence), "vkCreateFence");
        if (auto st = createModule(face_vert_spv, sizeof(face_vert_spv), vert); !st) return st;
        if (auto st = createModule(face_frag_spv, sizeof(face_frag_spv), frag); !st) return st;
        VkPushConstantRange pc{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, 112};
        VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        pl.pushConstantRangeCount = 1;
        pl.pPushConstantRanges = &pc;
        LABBRA_VK(vkCreatePipelineLayout(device, &pl, nullptr, &pipelineLayout), "vkCreatePipelineLayout");
        return initCompute();
    }

    Status createModule(const uint32_t* code, size_t bytes, VkShaderModule& out) {
        VkShaderModuleCreateInfo sm{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
        sm.codeSize = bytes;
        sm.pCode = code;
        LABBRA_VK(vkCreateShaderModule(device, &sm, nullptr, &out), "vkCreateShaderModule");
        return {};
    }

    Status initCompute() {
        if (auto st = createModule(deform_comp_spv, sizeof(deform_comp_spv), deformModule); !st) return st;
        if (auto st = createModule(normals_comp_spv, sizeof(normals_comp_spv), normalsModule); !st) return st;
        VkDescriptorSetLayoutBinding bindings[kComputeBindings]{};
        for (uint32_t i = 0; i < kComputeBindings; ++i)
            bindings[i] = {
                i, i == kFrameBinding ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER_DYNAMIC : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
        VkDescriptorSetLayoutCreateInfo dl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        dl.bindingCount = kComputeBindings;
        dl.pBindings = bindings;
        LABBRA_VK(vkCreateDescriptorSetLayout(device, &dl, nullptr, &computeSetLayout), "vkCreateDescriptorSetLayout");
        VkPushConstantRange pc{VK_SHADER_STAGE_COMPUTE_BIT, 0, 8};
        VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        pl.setLayoutCount = 1;
        pl.pSetLayouts = &computeSetLayout;
        pl.pushConstantRangeCount = 1;
        pl.pPushConstantRanges = &pc;
        LABBRA_VK(vkCreatePipelineLayout(device, &pl, nullptr, &computeLayout), "vkCreatePipelineLayout");
        if (auto st = createModule(face_normals_comp_spv, sizeof(face_normals_comp_spv), faceNormalsModule); !st)
            return st;
        if (auto st = createModule(morph_comp_spv, sizeof(morph_comp_spv), morphModule); !st) return st;
        for (auto [module, out] :
             {std::pair{deformModule, &deformPipeline}, std::pair{normalsModule, &normalsPipeline},
              std::pair{morphModule, &morphPipeline}, std::pair{faceNormalsModule, &faceNormalsPipeline}}) {
            VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
            ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
            ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
            ci.stage.module = module;
            ci.stage.pName = "main";
            ci.layout = computeLayout;
            LABBRA_VK(vkCreateComputePipelines(device, VK_NULL_HANDLE, 1, &ci, nullptr, out),
                      "vkCreateComputePipelines");
        }
        VkDescriptorPoolSize sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2 * kComputeBindings},
                                         {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER_DYNAMIC, 2}};
        VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        dp.maxSets = 2;
        dp.poolSizeCount = 2;
        dp.pPoolSizes = sizes;
        LABBRA_VK(vkCreateDescriptorPool(device, &dp, nullptr, &descriptorPool), "vkCreateDescriptorPool");
        VkDescriptorSetAllocateInfo da{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
        da.descriptorPool = descriptorPool;
        da.descriptorSetCount = 1;
        da.pSetLayouts = &computeSetLayout;
        LABBRA_VK(vkAllocateDescriptorSets(device, &da, &computeSet), "vkAllocateDescriptorSets");
        LABBRA_VK(vkAllocateDescriptorSets(device, &da, &morphSet), "vkAllocateDescriptorSets");
        return {};
    }

    static constexpr uint32_t kComputeBindings = 11;
    static constexpr uint32_t kFrameBinding = 5;  // per-frame data, a dynamic offset per batch slot
    static constexpr uint32_t kMaxBatch = 8;      // frames recorded into one submission
    uint32_t readbackSlots = 0;                   // frames the readback buffer holds
    VkDeviceSize frameStride = 0;                 // FrameData size rounded to the offset alignment
    VkDeviceSize minStorageAlignment = 16;
    static constexpr uint32_t kGroupSize = 64;     // local_size_x of both compute shaders
    static constexpr uint32_t kMaxGroups = 65535;  // maxComputeWorkGroupCount[0] guaranteed minimum

    void destroyRig() {
        for (Buffer* b : {&rest, &translationOffsets, &translations, &rotationOffsets, &rotations, &frameData,
                          &triangles, &adjacencyOffsets, &adjacentTriangles, &morphDeltas, &faceNormals})
            destroyBuffer(*b);
        rigVertexCount = 0;
    }

    template <class T>
    Status upload(Buffer& b, const std::vector<T>& data) {
        if (auto st = createBuffer(b, VkDeviceSize(data.size() * sizeof(T)), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT); !st)
            return st;
        if (!data.empty()) std::memcpy(b.mapped, data.data(), data.size() * sizeof(T));
        return {};
    }

    // Records both compute passes: positions, then normals, writing the vertex buffer.
    void writeFrameData(uint32_t slot, const FapFrame& frame) {
        const gpu::FrameData data = makeFrameData(rigChannels, frame);
        std::memcpy(static_cast<uint8_t*>(frameData.mapped) + slot * frameStride, &data, sizeof(data));
    }

    void recordCompute(VkCommandBuffer cmd, uint32_t slot = 0) {
        // The previous frame's vertex fetch must be done before the buffer is rewritten (WAR).
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                             VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, 0, nullptr);
        const uint32_t offset = static_cast<uint32_t>(slot * frameStride);
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, computeLayout, 0, 1, &computeSet, 1, &offset);
        auto dispatchAll = [&](VkPipeline computePipeline, uint32_t total) {
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, computePipeline);
            for (uint32_t first = 0; first < total; first += kGroupSize * kMaxGroups) {
                const uint32_t count = std::min(total - first, kGroupSize * kMaxGroups);
                const uint32_t push[2] = {total, first};
                vkCmdPushConstants(cmd, computeLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, 8, push);
                vkCmdDispatch(cmd, (count + kGroupSize - 1) / kGroupSize, 1, 1);
            }
        };
        auto computeBarrier = [&](VkBuffer buffer) {
            bufferBarrier(cmd, buffer, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
        };
        dispatchAll(deformPipeline, rigVertexCount);  // positions
        computeBarrier(vertexBuffer.buffer);
        dispatchAll(faceNormalsPipeline, rigTriangleCount);  // face normals
        computeBarrier(faceNormals.buffer);
        dispatchAll(normalsPipeline, rigVertexCount);  // vertex normals
    }

    void bufferBarrier(VkCommandBuffer cmd, VkBuffer buffer, VkAccessFlags srcAccess, VkAccessFlags dstAccess,
                       VkPipelineStageFlags srcStage, VkPipelineStageFlags dstStage) {
        VkBufferMemoryBarrier b{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER};
        b.srcAccessMask = srcAccess;
        b.dstAccessMask = dstAccess;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.buffer = buffer;
        b.size = VK_WHOLE_SIZE;
        vkCmdPipelineBarrier(cmd, srcStage, dstStage, 0, 0, nullptr, 1, &b, 0, nullptr);
    }

    Status submitAndWait(VkCommandBuffer cmd) {
        LABBRA_VK(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
        VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        submit.commandBufferCount = 1;
        submit.pCommandBuffers = &cmd;
        LABBRA_VK(vkResetFences(device, 1, &fence), "vkResetFences");
        LABBRA_VK(vkQueueSubmit(queue, 1, &submit, fence), "vkQueueSubmit");
        LABBRA_VK(vkWaitForFences(device, 1, &fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
        return {};
    }

    // Uploads the frame, runs the compute passes alone and waits; the barrier makes the result
    // visible to `dstStage` (vertex input for a host that draws, host reads for readback).
    Status computeFrame(const FapFrame& frame, VkAccessFlags dstAccess, VkPipelineStageFlags dstStage,
                        const char* caller) {
        if (rigVertexCount == 0) return makeError(std::string(caller) + ": no rig set (Renderer::setRig)");
        writeFrameData(0, frame);
        if (auto st = beginCommands(); !st) return st;
        recordCompute(commandBuffer, 0);
        bufferBarrier(commandBuffer, vertexBuffer.buffer, VK_ACCESS_SHADER_WRITE_BIT, dstAccess,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, dstStage);
        return submitAndWait(commandBuffer);
    }

    Status beginCommands() {
        LABBRA_VK(vkResetCommandBuffer(commandBuffer, 0), "vkResetCommandBuffer");
        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
        LABBRA_VK(vkBeginCommandBuffer(commandBuffer, &begin), "vkBeginCommandBuffer");
        return {};
    }

    ~Impl() {
        if (device) {
            vkDeviceWaitIdle(device);
            destroyTarget();
            destroyBuffer(vertexBuffer);
            destroyBuffer(colorBuffer);
            destroyBuffer(indexBuffer);
            destroyRig();
            if (deformPipeline) vkDestroyPipeline(device, deformPipeline, nullptr);
            if (normalsPipeline) vkDestroyPipeline(device, normalsPipeline, nullptr);
            if (morphPipeline) vkDestroyPipeline(device, morphPipeline, nullptr);
            if (morphModule) vkDestroyShaderModule(device, morphModule, nullptr);
            if (faceNormalsPipeline) vkDestroyPipeline(device, faceNormalsPipeline, nullptr);
            if (faceNormalsModule) vkDestroyShaderModule(device, faceNormalsModule, nullptr);
            if (computeLayout) vkDestroyPipelineLayout(device, computeLayout, nullptr);
            if (descriptorPool) vkDestroyDescriptorPool(device, descriptorPool, nullptr);
            if (computeSetLayout) vkDestroyDescriptorSetLayout(device, computeSetLayout, nullptr);
            if (deformModule) vkDestroyShaderModule(device, deformModule, nullptr);
            if (normalsModule) vkDestroyShaderModule(device, normalsModule, nullptr);
            if (pipelineLayout) vkDestroyPipelineLayout(device, pipelineLayout, nullptr);
            if (vert) vkDestroyShaderModule(device, vert, nullptr);
            if (frag) vkDestroyShaderModule(device, frag, nullptr);
            if (fence) vkDestroyFence(device, fence, nullptr);
            if (commandPool) vkDestroyCommandPool(device, commandPool, nullptr);
            if (ownsDevice) vkDestroyDevice(device, nullptr);
        }
        if (messenger) {
            auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
            if (destroy) destroy(instance, messenger, nullptr);
        }
        if (instance && ownsDevice) vkDestroyInstance(instance, nullptr);
    }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
Renderer::~Renderer() = default;

Result<std::unique_ptr<Renderer>> Renderer::create(const RendererOptions& options) {
    std::unique_ptr<Renderer> renderer(new Renderer());
    if (auto st = renderer->impl_->init(options); !st) return st.error();
    return renderer;
}

std::string Renderer::deviceName() const { return impl_->deviceName; }

Result<std::unique_ptr<Renderer>> createRendererOnHostDevice(const HostVulkanDevice& host) {
    if (!host.instance || !host.physicalDevice || !host.device || !host.queue)
        return makeError("createRendererOnHostDevice: instance, physical device, device and queue are all required");
    uint32_t count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(host.physicalDevice, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(host.physicalDevice, &count, families.data());
    if (host.queueFamilyIndex >= count)
        return makeError("createRendererOnHostDevice: queue family " + std::to_string(host.queueFamilyIndex) +
                         " does not exist on this device");
    const VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
    if ((families[host.queueFamilyIndex].queueFlags & need) != need)
        return makeError("createRendererOnHostDevice: queue family " + std::to_string(host.queueFamilyIndex) +
                         " lacks graphics or compute");
    auto renderer = Renderer::createEmpty();
    Renderer::Impl& m = *renderer->impl_;
    m.ownsDevice = false;
    m.instance = host.instance;
    m.physical = host.physicalDevice;
    m.device = host.device;
    m.queueFamily = host.queueFamilyIndex;
    m.queue = host.queue;
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(m.physical, &props);
    m.deviceName = props.deviceName;
    m.minStorageAlignment = std::max<VkDeviceSize>(16, props.limits.minStorageBufferOffsetAlignment);
    vkGetPhysicalDeviceMemoryProperties(m.physical, &m.memoryProperties);
    if (auto st = m.initOnDevice(); !st) return st.error();
    return renderer;
}

DeformedVertexBuffer deformedVertexBuffer(const Renderer& renderer) {
    const Renderer::Impl& m = *renderer.impl_;
    DeformedVertexBuffer out;
    out.buffer = m.vertexBuffer.buffer;
    out.size = m.vertexBuffer.size;
    return out;
}

std::unique_ptr<Renderer> Renderer::createEmpty() { return std::unique_ptr<Renderer>(new Renderer()); }

std::vector<std::string> Renderer::validationMessages() const {
    std::lock_guard lock(impl_->messageMutex);
    return impl_->messages;
}

Status Renderer::setMesh(const FaceMesh& mesh) {
    Impl& m = *impl_;
    if (mesh.positions.empty() || mesh.indices.empty()) return makeError("setMesh: the mesh is empty");
    if (mesh.colors.size() != mesh.positions.size() || mesh.details.size() != mesh.positions.size())
        return makeError("setMesh: one colour and one detail per vertex expected");
    vkDeviceWaitIdle(m.device);
    m.destroyRig();  // the rig refers to the old vertex buffer
    m.destroyBuffer(m.vertexBuffer);
    m.destroyBuffer(m.colorBuffer);
    m.destroyBuffer(m.indexBuffer);
    m.vertexCount = static_cast<uint32_t>(mesh.positions.size());
    m.indexCount = static_cast<uint32_t>(mesh.indices.size());
    if (auto st = m.createBuffer(m.vertexBuffer, VkDeviceSize(m.vertexCount) * 24,
                                 VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
        !st)
        return st;
    if (auto st = m.createBuffer(m.colorBuffer, VkDeviceSize(m.vertexCount) * 32, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
        !st)
        return st;
    if (auto st = m.createBuffer(m.indexBuffer, VkDeviceSize(m.indexCount) * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT); !st)
        return st;
    auto* attrs = static_cast<float*>(m.colorBuffer.mapped);
    for (size_t i = 0; i < mesh.colors.size(); ++i) {
        std::memcpy(attrs + i * 8, &mesh.colors[i], 16);
        std::memcpy(attrs + i * 8 + 4, &mesh.details[i], 16);
    }
    std::memcpy(m.indexBuffer.mapped, mesh.indices.data(), mesh.indices.size() * 4);
    return {};
}

CameraPose cameraPose(View view, float zoom, Vec3 target) {
    // A portrait lens: ~16 degrees vertical field of view, 1.15 m from the face; zoom narrows it.
    Vec3 eye;
    const float distance = 1150.f;
    switch (view) {
        case View::Front: eye = target + Vec3(0.f, 10.f, distance); break;
        case View::Profile: eye = target + Vec3(-distance, 10.f, 0.f); break;
        case View::ThreeQuarter: eye = target + Vec3(-distance * 0.62f, 60.f, distance * 0.78f); break;
    }
    return {eye, target, 2.f * std::atan(std::tan(glm::radians(8.f)) / zoom)};
}

namespace {

struct CameraSetup {
    glm::mat4 viewProjection;
    glm::vec3 eye;
};

CameraSetup makeCamera(View view, float aspect, float zoom, Vec3 target) {
    const CameraPose pose = cameraPose(view, zoom, target);
    const glm::mat4 viewM = glm::lookAt(toGlm(pose.eyeMm), toGlm(pose.targetMm), glm::vec3(0, 1, 0));
    glm::mat4 proj = glm::perspective(pose.fovYRad, aspect, 200.f, 3000.f);
    const glm::vec3 eye = toGlm(pose.eyeMm);
    proj[1][1] *= -1.f;  // Vulkan clip space: y down
    return {proj * viewM, eye};
}

}  // namespace

namespace {

// Box filter in linear light: sRGB bytes -> linear (table) -> mean -> sRGB (nearest code).
constexpr int kEncodeBuckets = 4096;

void downsample(const uint8_t* src, int srcWidth, int ss, Image& image) {
    static const auto tables = [] {
        struct T {
            float toLinear[256];
            float thresholds[257];
            uint8_t start[kEncodeBuckets + 1];
        } t{};
        auto decode = [](float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); };
        for (int i = 0; i < 256; ++i) t.toLinear[i] = decode(float(i) / 255.f);
        // thresholds[i]: the linear value halfway between code i-1 and code i (thresholds[256]
        // stops the search). start[b]: how many thresholds lie at or below b / kEncodeBuckets, where
        // the search for a value in bucket b begins; it then steps over the few thresholds inside
        // the bucket. The same code as a binary search over all 255, in a step or two.
        for (int i = 1; i < 256; ++i) t.thresholds[i] = decode((float(i) - 0.5f) / 255.f);
        t.thresholds[256] = 2.f;
        for (int b = 0; b <= kEncodeBuckets; ++b) {
            const float edge = float(b) / float(kEncodeBuckets);
            int code = 0;
            while (code < 255 && t.thresholds[code + 1] <= edge) ++code;
            t.start[b] = static_cast<uint8_t>(code);
        }
        return t;
    }();
    const float inv = 1.f / float(ss * ss);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            for (int c = 0; c < 4; ++c) {
                float sum = 0.f;
                for (int dy = 0; dy < ss; ++dy)
                    for (int dx = 0; dx < ss; ++dx) {
                        const uint8_t v = src[((size_t(y) * ss + dy) * size_t(srcWidth) + size_t(x) * ss + dx) * 4 + c];
                        sum += c == 3 ? float(v) / 255.f : tables.toLinear[v];
                    }
                const float mean = sum * inv;
                uint8_t out;
                if (c == 3) {
                    out = static_cast<uint8_t>(std::lround(mean * 255.f));
                } else {
                    const int bucket = std::clamp(int(mean * float(kEncodeBuckets)), 0, kEncodeBuckets);
                    int code = tables.start[bucket];
                    while (tables.thresholds[code + 1] <= mean) ++code;
                    out = static_cast<uint8_t>(code);
                }
                image.rgba[(size_t(y) * image.width + x) * 4 + c] = out;
            }
}

}  // namespace

// Shared by render(), renderFrame() and renderFrames(): prepares the target, then records `count`
// frames into one submission: for each, `recordBefore(cmd, slot)` (the compute pass, or nothing),
// the raster pass and the copy into readback slot `slot`; one submit and wait; downloads.
template <class RecordBefore>
static Result<std::vector<Image>> rasterFrames(Renderer::Impl& m, const RenderOptions& options, uint32_t count,
                                               RenderSummary* summary, RecordBefore&& recordBefore) {
    const int ss = options.supersample;
    if (m.width != options.width * ss || m.height != options.height * ss || m.samples != options.samples) {
        vkDeviceWaitIdle(m.device);
        if (auto st = m.createTarget(options.width * ss, options.height * ss, options.samples); !st) return st.error();
    }
    if (count == 0 || count > m.readbackSlots)
        return makeError("rasterFrames: batch of " + std::to_string(count) + " frames exceeds " +
                         std::to_string(m.readbackSlots));
    const auto start = std::chrono::steady_clock::now();
    if (auto st = m.beginCommands(); !st) return st.error();
    VkCommandBuffer cmd = m.commandBuffer;
    const VkDeviceSize frameBytes = VkDeviceSize(m.width) * m.height * 4;
    const CameraSetup cam = makeCamera(options.view, float(m.width) / float(m.height), options.zoom, options.lookAtMm);
    struct {
        glm::mat4 vp;
        glm::vec4 eye;
        glm::vec4 key;  // xyz direction (normalised in the shader), w intensity
        glm::vec4 fill;
    } push{cam.viewProjection, glm::vec4(cam.eye, 1.f),
           glm::vec4(toGlm(options.keyLightDirection), options.keyLightIntensity),
           glm::vec4(toGlm(options.fillLightDirection), options.fillLightIntensity)};
    static_assert(sizeof(push) == 112);
    for (uint32_t slot = 0; slot < count; ++slot) {
        recordBefore(cmd, slot);
        VkClearValue clears[3]{};
        clears[0].color = {{options.background.x, options.background.y, options.background.z, 1.f}};
        clears[1].depthStencil = {1.f, 0};
        clears[2].color = clears[0].color;
        VkRenderPassBeginInfo rpb{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
        rpb.renderPass = m.renderPass;
        rpb.framebuffer = m.framebuffer;
        rpb.renderArea = {{0, 0}, {static_cast<uint32_t>(m.width), static_cast<uint32_t>(m.height)}};
        rpb.clearValueCount = options.samples > 1 ? 3 : 2;
        rpb.pClearValues = clears;
        vkCmdBeginRenderPass(cmd, &rpb, VK_SUBPASS_CONTENTS_INLINE);
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, m.pipeline);
        VkViewport viewport{0.f, 0.f, float(m.width), float(m.height), 0.f, 1.f};
        VkRect2D scissor{{0, 0}, {static_cast<uint32_t>(m.width), static_cast<uint32_t>(m.height)}};
        vkCmdSetViewport(cmd, 0, 1, &viewport);
        vkCmdSetScissor(cmd, 0, 1, &scissor);
        vkCmdPushConstants(cmd, m.pipelineLayout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, 112,
                           &push);
        VkBuffer vbs[2] = {m.vertexBuffer.buffer, m.colorBuffer.buffer};
        VkDeviceSize offs[2] = {0, 0};
        vkCmdBindVertexBuffers(cmd, 0, 2, vbs, offs);
        vkCmdBindIndexBuffer(cmd, m.indexBuffer.buffer, 0, VK_INDEX_TYPE_UINT32);
        vkCmdDrawIndexed(cmd, m.indexCount, 1, 0, 0, 0);
        vkCmdEndRenderPass(cmd);
        VkBufferImageCopy copy{};
        copy.bufferOffset = slot * frameBytes;
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageExtent = {static_cast<uint32_t>(m.width), static_cast<uint32_t>(m.height), 1};
        vkCmdCopyImageToBuffer(cmd, m.resolve.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, m.readback.buffer, 1, &copy);
    }
    m.bufferBarrier(cmd, m.readback.buffer, VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_HOST_READ_BIT,
                    VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT);
    if (auto st = m.submitAndWait(cmd); !st) return st.error();
    std::vector<Image> images(count);
    for (uint32_t slot = 0; slot < count; ++slot) {
        Image& image = images[slot];
        image.width = options.width;
        image.height = options.height;
        image.rgba.resize(static_cast<size_t>(options.width) * options.height * 4);
        const auto* src = static_cast<const uint8_t*>(m.readback.mapped) + slot * frameBytes;
        if (ss == 1)
            std::memcpy(image.rgba.data(), src, image.rgba.size());
        else
            downsample(src, m.width, ss, image);
    }
    if (summary) {
        summary->deviceName = m.deviceName;
        summary->gpuMilliseconds =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    return images;
}

Result<Image> Renderer::render(std::span<const Vec3> positions, std::span<const Vec3> normals,
                               const RenderOptions& options, RenderSummary* summary) {
    Impl& m = *impl_;
    std::string why;
    if (!options.isValid(&why)) return makeError("RenderOptions: " + why);
    if (m.vertexCount == 0) return makeError("render: no mesh set");
    if (positions.size() != m.vertexCount || normals.size() != m.vertexCount)
        return makeError("render: expected " + std::to_string(m.vertexCount) + " positions and normals");
    auto* dst = static_cast<float*>(m.vertexBuffer.mapped);
    for (size_t i = 0; i < positions.size(); ++i) {
        dst[i * 6 + 0] = positions[i].x;
        dst[i * 6 + 1] = positions[i].y;
        dst[i * 6 + 2] = positions[i].z;
        dst[i * 6 + 3] = normals[i].x;
        dst[i * 6 + 4] = normals[i].y;
        dst[i * 6 + 5] = normals[i].z;
    }
    auto images = rasterFrames(m, options, 1, summary, [](VkCommandBuffer, uint32_t) {});
    if (!images) return images.error();
    return std::move(images.value().front());
}

Status Renderer::setRig(const DeformRig& rig) {
    Impl& m = *impl_;
    if (m.vertexCount == 0) return makeError("setRig: set the mesh first");
    if (rig.vertexCount != m.vertexCount)
        return makeError("setRig: the rig has " + std::to_string(rig.vertexCount) + " vertices, the mesh " +
                         std::to_string(m.vertexCount));
    vkDeviceWaitIdle(m.device);
    m.destroyRig();
    if (auto st = m.upload(m.rest, rig.restPositions); !st) return st;
    if (auto st = m.upload(m.translationOffsets, rig.translationOffsets); !st) return st;
    if (auto st = m.upload(m.translations, rig.translations); !st) return st;
    if (auto st = m.upload(m.rotationOffsets, rig.rotationOffsets); !st) return st;
    if (auto st = m.upload(m.rotations, rig.rotations); !st) return st;
    if (auto st = m.upload(m.triangles, rig.triangles); !st) return st;
    if (auto st = m.upload(m.adjacencyOffsets, rig.adjacencyOffsets); !st) return st;
    if (auto st = m.upload(m.adjacentTriangles, rig.adjacentTriangles); !st) return st;
    m.frameStride =
        (sizeof(gpu::FrameData) + m.minStorageAlignment - 1) / m.minStorageAlignment * m.minStorageAlignment;
    if (auto st = m.createBuffer(m.frameData, m.frameStride * Impl::kMaxBatch, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT); !st)
        return st;
    m.rigTriangleCount = static_cast<uint32_t>(rig.triangles.size() / 3);
    if (auto st =
            m.createBuffer(m.faceNormals, VkDeviceSize(m.rigTriangleCount) * 12, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
        !st)
        return st;
    const Buffer* buffers[Impl::kComputeBindings] = {
        &m.rest,         &m.translationOffsets, &m.translations,     &m.rotationOffsets,   &m.rotations,  &m.frameData,
        &m.vertexBuffer, &m.triangles,          &m.adjacencyOffsets, &m.adjacentTriangles, &m.faceNormals};
    VkDescriptorBufferInfo infos[Impl::kComputeBindings];
    VkWriteDescriptorSet writes[Impl::kComputeBindings];
    for (uint32_t i = 0; i < Impl::kComputeBindings; ++i) {
        const bool frameBinding = i == Impl::kFrameBinding;
        infos[i] = {buffers[i]->buffer, 0, frameBinding ? VkDeviceSize(sizeof(gpu::FrameData)) : VK_WHOLE_SIZE};
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = m.computeSet;
        writes[i].dstBinding = i;
        writes[i].descriptorCount = 1;
        writes[i].descriptorType =
            frameBinding ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER_DYNAMIC : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(m.device, Impl::kComputeBindings, writes, 0, nullptr);
    m.rigChannels = {};
    m.rigChannels.channels = rig.channels;
    m.rigVertexCount = rig.vertexCount;
    return {};
}

Result<Image> Renderer::renderFrame(const FapFrame& frame, const RenderOptions& options, RenderSummary* summary) {
    auto images = renderFrames(std::span<const FapFrame>(&frame, 1), options, summary);
    if (!images) return images.error();
    return std::move(images.value().front());
}

Result<std::vector<Image>> Renderer::renderFrames(std::span<const FapFrame> frames, const RenderOptions& options,
                                                  RenderSummary* summary) {
    Impl& m = *impl_;
    std::string why;
    if (!options.isValid(&why)) return makeError("RenderOptions: " + why);
    if (m.rigVertexCount == 0) return makeError("renderFrames: no rig set (Renderer::setRig)");
    std::vector<Image> out;
    out.reserve(frames.size());
    for (size_t first = 0; first < frames.size();) {
        // The target may be (re)created by rasterFrames; size the batch from its capacity.
        const int ss = options.supersample;
        if (m.width != options.width * ss || m.height != options.height * ss || m.samples != options.samples) {
            vkDeviceWaitIdle(m.device);
            if (auto st = m.createTarget(options.width * ss, options.height * ss, options.samples); !st)
                return st.error();
        }
        const auto count =
            static_cast<uint32_t>(std::min<size_t>(frames.size() - first, std::min(m.readbackSlots, Impl::kMaxBatch)));
        for (uint32_t slot = 0; slot < count; ++slot) m.writeFrameData(slot, frames[first + slot]);
        auto images = rasterFrames(m, options, count, summary, [&](VkCommandBuffer cmd, uint32_t slot) {
            m.recordCompute(cmd, slot);
            m.bufferBarrier(cmd, m.vertexBuffer.buffer, VK_ACCESS_SHADER_WRITE_BIT, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                            VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT);
        });
        if (!images) return images.error();
        for (Image& image : images.value()) out.push_back(std::move(image));
        first += count;
    }
    return out;
}

Status Renderer::setMorphTargets(const std::vector<float>& deltas) {
    Impl& m = *impl_;
    if (m.rigVertexCount == 0) return makeError("setMorphTargets: set the rig first (rest positions)");
    if (deltas.size() != size_t(66) * m.rigVertexCount * 3)
        return makeError("setMorphTargets: expected 66 shapes of " + std::to_string(m.rigVertexCount) + " x 3 floats");
    vkDeviceWaitIdle(m.device);
    m.destroyBuffer(m.morphDeltas);
    if (auto st = m.upload(m.morphDeltas, deltas); !st) return st;
    const Buffer* buffers[4] = {&m.rest, &m.morphDeltas, &m.frameData, &m.vertexBuffer};
    const uint32_t bindings[4] = {0, 1, 5, 6};
    VkDescriptorBufferInfo infos[4];
    VkWriteDescriptorSet writes[4];
    for (int i = 0; i < 4; ++i) {
        const bool frameBinding = bindings[i] == Impl::kFrameBinding;
        infos[i] = {buffers[i]->buffer, 0, frameBinding ? VkDeviceSize(sizeof(gpu::FrameData)) : VK_WHOLE_SIZE};
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = m.morphSet;
        writes[i].dstBinding = bindings[i];
        writes[i].descriptorCount = 1;
        writes[i].descriptorType =
            frameBinding ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER_DYNAMIC : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(m.device, 4, writes, 0, nullptr);
    return {};
}

Status Renderer::runMorphTargets(const FapFrame& frame) {
    Impl& m = *impl_;
    if (m.morphDeltas.buffer == VK_NULL_HANDLE) return makeError("runMorphTargets: no morph targets set");
    m.writeFrameData(0, frame);
    if (auto st = m.beginCommands(); !st) return st;
    VkCommandBuffer cmd = m.commandBuffer;
    vkCmdPipelineBarrier(
        cmd, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT | VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, 0, nullptr);
    const uint32_t zeroOffset = 0;
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, m.computeLayout, 0, 1, &m.morphSet, 1, &zeroOffset);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, m.morphPipeline);
    for (uint32_t first = 0; first < m.rigVertexCount; first += Impl::kGroupSize * Impl::kMaxGroups) {
        const uint32_t count = std::min(m.rigVertexCount - first, Impl::kGroupSize * Impl::kMaxGroups);
        const uint32_t push[2] = {m.rigVertexCount, first};
        vkCmdPushConstants(cmd, m.computeLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, 8, push);
        vkCmdDispatch(cmd, (count + Impl::kGroupSize - 1) / Impl::kGroupSize, 1, 1);
    }
    m.bufferBarrier(cmd, m.vertexBuffer.buffer, VK_ACCESS_SHADER_WRITE_BIT, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                    VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT);
    return m.submitAndWait(cmd);
}

Status Renderer::runDeformation(const FapFrame& frame) {
    return impl_->computeFrame(frame, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT,
                               "runDeformation");
}

Status Renderer::deformOnGpu(const FapFrame& frame, std::vector<Vec3>& positions, std::vector<Vec3>& normals) {
    Impl& m = *impl_;
    if (auto st = m.computeFrame(frame, VK_ACCESS_HOST_READ_BIT, VK_PIPELINE_STAGE_HOST_BIT, "deformOnGpu"); !st)
        return st;
    positions.resize(m.rigVertexCount);
    normals.resize(m.rigVertexCount);
    const auto* src = static_cast<const float*>(m.vertexBuffer.mapped);
    for (uint32_t i = 0; i < m.rigVertexCount; ++i) {
        const float* vertex = src + size_t(i) * 6;
        positions[i] = {vertex[0], vertex[1], vertex[2]};
        normals[i] = {vertex[3], vertex[4], vertex[5]};
    }
    return {};
}

}  // namespace labbra
