// Rendering a FAP animation to a PNG sequence or to an MP4 (H.264, yuv420p) through ffmpeg,
// optionally with an audio track. The operation behind `labbra render`.
#pragma once

#include <functional>
#include <string>

#include "labbra/gpu/face_renderer.h"
#include "labbra/gpu/render.h"
#include "labbra/media/scene.h"
#include "labbra/mpeg4/animation.h"
#include "labbra/util/result.h"

namespace labbra {

struct RenderProgress {
    int framesDone = 0;
    int frameCount = 0;
    double elapsedS = 0.0;
};

struct AnimationRenderOptions {
    // The FAPs of each frame: animation.evaluate(t), or `frames(t)` when set (a speech animation);
    // animation.fps and animation.durationS give the frame count either way.
    FapAnimation animation;
    std::function<FapFrame(double timeS)> frames;
    // Drawn onto each finished frame (captions); frame index and its time.
    std::function<void(int frame, double timeS, Image& image)> overlay;
    // A path ending in .mp4 (video through ffmpeg) or a directory (frame_00000.png, ...).
    std::string output;
    std::string audioPath;    // optional WAV muxed into the MP4
    std::string audioFilter;  // optional ffmpeg audio filter, e.g. "atempo=0.5" (slow, same pitch)
    RenderOptions render;
    Layout layout = Layout::Single;
    std::string zonesPath;                 // optional zones.json replacing the default head's
    FaceRenderer* faceRenderer = nullptr;  // optional: render with this one instead of building the default head
    bool validation = false;
    int crf = 18;            // x264 quality (lower is better)
    int encoderThreads = 0;  // x264 threads; 0: ffmpeg's choice (by core count). A fixed count
                             // gives the same MP4 bytes on every machine
    std::string ffmpegPath = "ffmpeg";
    // Called after each frame from the rendering thread; the library itself never prints.
    std::function<void(const RenderProgress&)> onProgress;
    bool isValid(std::string* why) const;
};

struct AnimationRenderSummary {
    std::string deviceName;
    int frames = 0;
    double fps = 0.0;
    double wallS = 0.0;
    double realTimeFactor = 0.0;  // seconds of animation per second of wall time
    std::string output;
    std::string briefReport() const;  // one line
};

Result<AnimationRenderSummary> renderAnimation(const AnimationRenderOptions& options);

}  // namespace labbra
