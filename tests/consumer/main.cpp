// The smallest game-side use of labbra: the host creates its own Vulkan instance and device
// (with validation), hands them to the engine, loads the default head, applies a FAP frame,
// renders one image and checks that the engine left the host's device in working order.
// usage: labbra_consumer OUT.png   (exit 0 on success)
#include <cstdio>
#include <vector>

#include <labbra/face/deform.h>
#include <labbra/face/head.h>
#include <labbra/gpu/render.h>
#include <labbra/gpu/vulkan_interop.h>
#include <labbra/mpeg4/mpeg4.h>

namespace {

int validationMessages = 0;

VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                         VkDebugUtilsMessageTypeFlagsEXT,
                                         const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        std::fprintf(stderr, "validation: %s\n", data->pMessage);
        ++validationMessages;
    }
    return VK_FALSE;
}

int fail(const char* what) {
    std::fprintf(stderr, "labbra_consumer: %s\n", what);
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) return fail("usage: labbra_consumer OUT.png");
    // ---- the host's Vulkan objects ----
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
    VkInstance instance = VK_NULL_HANDLE;
    if (vkCreateInstance(&ici, nullptr, &instance) != VK_SUCCESS) return fail("cannot create a Vulkan instance");
    VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    dbg.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
    dbg.pfnUserCallback = &onMessage;
    auto createMessenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
    auto destroyMessenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    if (!createMessenger || createMessenger(instance, &dbg, nullptr, &messenger) != VK_SUCCESS)
        return fail("no debug messenger");
    uint32_t count = 1;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    vkEnumeratePhysicalDevices(instance, &count, &physical);
    if (!physical) return fail("no Vulkan device");
    uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, props.data());
    uint32_t family = UINT32_MAX;
    for (uint32_t i = 0; i < families; ++i)
        if ((props[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) && (props[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) family = i;
    if (family == UINT32_MAX) return fail("no graphics+compute queue");
    const float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueFamilyIndex = family;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    VkDevice device = VK_NULL_HANDLE;
    if (vkCreateDevice(physical, &dci, nullptr, &device) != VK_SUCCESS) return fail("cannot create a device");
    VkQueue queue = VK_NULL_HANDLE;
    vkGetDeviceQueue(device, family, 0, &queue);

    int status = 0;
    {
        // ---- labbra on the host's device ----
        auto renderer = labbra::createRendererOnHostDevice({instance, physical, device, family, queue});
        if (!renderer) return fail(renderer.error().message.c_str());
        auto face = labbra::makeDefaultHead();
        if (!face) return fail(face.error().message.c_str());
        if (!(*renderer)->setMesh(face->mesh)) return fail("setMesh failed");
        auto rig = labbra::buildRig(*face);
        if (!rig || !(*renderer)->setRig(*rig)) return fail("the rig failed");
        labbra::FapFrame faps;
        faps[3] = 500.f;             // open_jaw
        faps[53] = faps[54] = 80.f;  // stretch the outer lip corners
        labbra::RenderOptions ro;
        ro.width = ro.height = 256;
        auto image = (*renderer)->renderFrame(faps, ro);
        if (!image) return fail(image.error().message.c_str());
        if (auto st = labbra::writePng(*image, argv[1]); !st) return fail(st.error().message.c_str());
        std::printf("labbra_consumer: rendered %dx%d on %s into %s\n", image->width, image->height,
                    (*renderer)->deviceName().c_str(), argv[1]);
    }
    // The engine is gone; the host's device still works.
    if (vkDeviceWaitIdle(device) != VK_SUCCESS) status = fail("the host's device is broken");
    vkDestroyDevice(device, nullptr);
    destroyMessenger(instance, messenger, nullptr);
    vkDestroyInstance(instance, nullptr);
    if (validationMessages > 0) status = fail("validation messages (see above)");
    return status;
}
