// A game passes its own Vulkan instance, device and queue: labbra renders and deforms on them,
// bit-exactly, validation-clean, and leaves the host's objects alive when it is destroyed.
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "labbra/gpu/vulkan_interop.h"
#include "test_support.h"

using labbra::Vec3;
namespace {

std::vector<std::string> g_messages;  // test-only sink for the host's debug messenger
std::mutex g_mutex;

VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                         VkDebugUtilsMessageTypeFlagsEXT,
                                         const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        std::lock_guard lock(g_mutex);
        g_messages.emplace_back(data->pMessage);
    }
    return VK_FALSE;
}

struct Host {
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    uint32_t family = 0;
    VkQueue queue = VK_NULL_HANDLE;
};

Host makeHost() {
    Host h;
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.apiVersion = VK_API_VERSION_1_2;
    const char* layers[] = {"VK_LAYER_KHRONOS_validation"};
    const char* extensions[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME};
    VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = enables;
    VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ici.pNext = &features;
    ici.pApplicationInfo = &app;
    ici.enabledLayerCount = 1;
    ici.ppEnabledLayerNames = layers;
    ici.enabledExtensionCount = 1;
    ici.ppEnabledExtensionNames = extensions;
    EXPECT_EQ(vkCreateInstance(&ici, nullptr, &h.instance), VK_SUCCESS);
    VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    dbg.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                      VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    dbg.pfnUserCallback = &onMessage;
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkCreateDebugUtilsMessengerEXT"));
    EXPECT_EQ(create(h.instance, &dbg, nullptr, &h.messenger), VK_SUCCESS);
    uint32_t count = 1;
    vkEnumeratePhysicalDevices(h.instance, &count, &h.physical);
    uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(h.physical, &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(h.physical, &families, props.data());
    for (uint32_t i = 0; i < families; ++i)
        if ((props[i].queueFlags & (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) ==
            (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) {
            h.family = i;
            break;
        }
    const float priority = 1.f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueFamilyIndex = h.family;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    EXPECT_EQ(vkCreateDevice(h.physical, &dci, nullptr, &h.device), VK_SUCCESS);
    vkGetDeviceQueue(h.device, h.family, 0, &h.queue);
    return h;
}

}  // namespace

TEST(HostDevice, RendersAndDeformsOnTheHostsDeviceAndLeavesItAlive) {
    const auto& head = labbra::test::defaultHead();
    Host h = makeHost();
    ASSERT_NE(h.device, VK_NULL_HANDLE);
    {
        auto renderer = labbra::createRendererOnHostDevice({h.instance, h.physical, h.device, h.family, h.queue});
        ASSERT_TRUE(renderer.ok()) << renderer.error().message;
        ASSERT_TRUE(renderer.value()->setMesh(head.face.mesh).ok());
        ASSERT_TRUE(renderer.value()->setRig(head.rig).ok());
        labbra::FapFrame frame;
        frame[3] = 400.f;
        frame[23] = 10000.f;
        std::vector<Vec3> gp, gn, cp, cn;
        ASSERT_TRUE(renderer.value()->deformOnGpu(frame, gp, gn).ok());
        labbra::deform(head.rig, frame, cp, cn);
        EXPECT_EQ(0, std::memcmp(gp.data(), cp.data(), gp.size() * 12));
        EXPECT_EQ(0, std::memcmp(gn.data(), cn.data(), gn.size() * 12));
        labbra::RenderOptions o;
        o.width = o.height = 64;
        EXPECT_TRUE(renderer.value()->renderFrame(frame, o).ok());
        ASSERT_TRUE(renderer.value()->runDeformation(frame).ok());
        const labbra::DeformedVertexBuffer vb = labbra::deformedVertexBuffer(*renderer.value());
        EXPECT_NE(vb.buffer, VK_NULL_HANDLE);
        EXPECT_GE(vb.size, head.face.mesh.vertexCount() * 24u);
    }
    // The host's device and queue still work after labbra is gone.
    EXPECT_EQ(vkDeviceWaitIdle(h.device), VK_SUCCESS);
    EXPECT_EQ(vkQueueWaitIdle(h.queue), VK_SUCCESS);
    vkDestroyDevice(h.device, nullptr);
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkDestroyDebugUtilsMessengerEXT"));
    destroy(h.instance, h.messenger, nullptr);
    vkDestroyInstance(h.instance, nullptr);
    for (const auto& m : g_messages) ADD_FAILURE() << "validation: " << m;
}

TEST(HostDevice, RefusesIncompleteHandles) {
    auto r = labbra::createRendererOnHostDevice({});
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("required"), std::string::npos);
}
