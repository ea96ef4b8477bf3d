#include "gpu/vulkan_context.h"

#include <algorithm>
#include <cstring>

namespace labbra::gpu {

std::string vkErr(const char* what, VkResult r) {
    return std::string(what) + " failed (VkResult " + std::to_string(static_cast<int>(r)) + ")";
}

VKAPI_ATTR VkBool32 VKAPI_CALL VulkanContext::onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                        VkDebugUtilsMessageTypeFlagsEXT,
                                                        const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
    auto* self = static_cast<VulkanContext*>(user);
    std::lock_guard lock(self->messageMutex_);
    self->messages_.emplace_back(data && data->pMessage ? data->pMessage : "(no message)");
    return VK_FALSE;
}

Status VulkanContext::create(const RendererOptions& options) {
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
    dbg.pfnUserCallback = &VulkanContext::onMessage;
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
        // Chained into the instance too, so that vkCreateInstance and vkDestroyInstance are
        // validated, which the messenger created below cannot see.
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
        auto createMessenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
        if (!createMessenger) return makeError("vkCreateDebugUtilsMessengerEXT unavailable");
        LABBRA_VK(createMessenger(instance, &dbg, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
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
    readDeviceProperties();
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
    return createCommands();
}

Status VulkanContext::adopt(const HostVulkanDevice& host) {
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
    ownsDevice_ = false;
    instance = host.instance;
    physical = host.physicalDevice;
    device = host.device;
    queueFamily = host.queueFamilyIndex;
    queue = host.queue;
    readDeviceProperties();
    return createCommands();
}

void VulkanContext::readDeviceProperties() {
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(physical, &props);
    deviceName = props.deviceName;
    minUniformAlignment = std::max<VkDeviceSize>(16, props.limits.minUniformBufferOffsetAlignment);
    maxTexelBufferElements = props.limits.maxTexelBufferElements;
    vkGetPhysicalDeviceMemoryProperties(physical, &memoryProperties);
}

Status VulkanContext::createCommands() {
    VkCommandPoolCreateInfo cp{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cp.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cp.queueFamilyIndex = queueFamily;
    LABBRA_VK(vkCreateCommandPool(device, &cp, nullptr, &commandPool_), "vkCreateCommandPool");
    VkCommandBufferAllocateInfo cba{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cba.commandPool = commandPool_;
    cba.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cba.commandBufferCount = 1;
    LABBRA_VK(vkAllocateCommandBuffers(device, &cba, &commandBuffer), "vkAllocateCommandBuffers");
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    LABBRA_VK(vkCreateFence(device, &fci, nullptr, &fence_), "vkCreateFence");
    return {};
}

Status VulkanContext::beginCommands() {
    LABBRA_VK(vkResetCommandBuffer(commandBuffer, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    LABBRA_VK(vkBeginCommandBuffer(commandBuffer, &begin), "vkBeginCommandBuffer");
    return {};
}

Status VulkanContext::submitAndWait() {
    LABBRA_VK(vkEndCommandBuffer(commandBuffer), "vkEndCommandBuffer");
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &commandBuffer;
    LABBRA_VK(vkResetFences(device, 1, &fence_), "vkResetFences");
    LABBRA_VK(vkQueueSubmit(queue, 1, &submit, fence_), "vkQueueSubmit");
    LABBRA_VK(vkWaitForFences(device, 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
    return {};
}

std::vector<std::string> VulkanContext::validationMessages() const {
    std::lock_guard lock(messageMutex_);
    return messages_;
}

VulkanContext::~VulkanContext() {
    if (device) {
        if (fence_) vkDestroyFence(device, fence_, nullptr);
        if (commandPool_) vkDestroyCommandPool(device, commandPool_, nullptr);
        if (ownsDevice_) vkDestroyDevice(device, nullptr);
    }
    if (messenger_) {
        auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
        if (destroy) destroy(instance, messenger_, nullptr);
    }
    if (instance && ownsDevice_) vkDestroyInstance(instance, nullptr);
}

}  // namespace labbra::gpu
