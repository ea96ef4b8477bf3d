// Animation rendering. The GPU deforms and rasterises frame n+1 while a writer thread encodes
// frame n (PNG) or pipes it to ffmpeg, so the two overlap.
#include "labbra/media/video.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>

#include <unistd.h>

#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/util/files.h"
#include "util/options.h"
#include "util/subprocess.h"

namespace labbra {

namespace {
// The files of a PNG sequence: frame_00000.png, frame_00001.png, ...
bool isFrameFileName(std::string_view name) {
    return name.size() == 15 && name.starts_with("frame_") && name.ends_with(".png") &&
           std::all_of(name.begin() + 6, name.begin() + 11, [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace

namespace fs = std::filesystem;

std::string AnimationRenderSummary::briefReport() const {
    char line[512];
    std::snprintf(line, sizeof line, "wrote %s: %d frames at %g fps in %.1f s (%.2fx real time, %s)", output.c_str(),
                  frames, fps, wallS, realTimeFactor, deviceName.c_str());
    return line;
}

bool AnimationRenderOptions::isValid(std::string* why) const {
    if (output.empty()) return invalid(why, "an output (-o out.mp4 or -o frames_dir/) is required");
    if (auto st = animation.validate(); !st) return invalid(why, st.error().message);
    if (crf < 0 || crf > 51) return invalid(why, "crf must be in [0, 51]");
    if (encoderThreads < 0 || encoderThreads > 64) return invalid(why, "encoderThreads must be in [0, 64]");
    if (!audioPath.empty() && !output.ends_with(".mp4")) return invalid(why, "an audio track needs an .mp4 output");
    if (!audioFilter.empty() && audioPath.empty()) return invalid(why, "an audio filter needs an audio track");
    return render.isValid(why);
}

namespace {

bool isVideoPath(const std::string& p) { return p.ends_with(".mp4"); }

// ffmpeg reading raw RGBA frames from a pipe. Spawned without a shell.
class FfmpegPipe {
public:
    Status open(const AnimationRenderOptions& o, int width, int height, const std::string& tmpPath) {
        char fpsText[32];
        std::snprintf(fpsText, sizeof fpsText, "%.6g", o.animation.fps);
        std::vector<std::string> args = {o.ffmpegPath,
                                         "-nostdin",
                                         "-y",
                                         "-loglevel",
                                         "error",
                                         "-f",
                                         "rawvideo",
                                         "-pix_fmt",
                                         "rgba",
                                         "-s",
                                         std::to_string(width) + "x" + std::to_string(height),
                                         "-r",
                                         fpsText,
                                         "-i",
                                         "-"};
        if (!o.audioPath.empty()) args.insert(args.end(), {"-i", o.audioPath});
        args.insert(args.end(), {"-map", "0:v"});
        if (!o.audioPath.empty()) {
            args.insert(args.end(), {"-map", "1:a"});
            if (!o.audioFilter.empty()) args.insert(args.end(), {"-af", o.audioFilter});
            args.insert(args.end(), {"-c:a", "aac", "-b:a", "160k"});
        }
        if (o.encoderThreads > 0) args.insert(args.end(), {"-threads", std::to_string(o.encoderThreads)});
        args.insert(args.end(), {"-c:v", "libx264", "-preset", "veryfast", "-crf", std::to_string(o.crf), "-pix_fmt",
                                 "yuv420p", "-r", fpsText, "-movflags", "+faststart", "-f", "mp4", tmpPath});
        auto child = ChildProcess::start(args, ChildStreams::InputPipeOutputDiscarded);
        if (!child)
            return makeError("cannot start '" + o.ffmpegPath + "' (" + child.error().message +
                             "): MP4 output needs ffmpeg (Debian: apt-get install ffmpeg)");
        child_ = std::move(child.value());
        return {};
    }
    Status write(const uint8_t* data, size_t size) {
        while (size > 0) {
            const ssize_t n = ::write(child_.fd(), data, size);
            if (n < 0) {
                if (errno == EINTR) continue;
                return makeError("ffmpeg stopped reading its input (is the output path writable?)");
            }
            data += n;
            size -= static_cast<size_t>(n);
        }
        return {};
    }
    // End of input: waits for ffmpeg to finish the file.
    Status close() {
        auto succeeded = child_.wait();
        if (!succeeded) return makeError("ffmpeg: " + succeeded.error().message);
        if (!*succeeded) return makeError("ffmpeg failed to encode the video");
        return {};
    }

private:
    ChildProcess child_;  // killed and reaped if the render fails half-way
};

// A bounded queue between the rendering thread and the writer thread.
struct FrameQueue {
    std::mutex mutex;
    std::condition_variable changed;
    std::deque<std::pair<int, Image>> frames;
    bool finished = false;
    bool failed = false;
    Error error;
    static constexpr size_t kCapacity = 12;
};

}  // namespace

Result<AnimationRenderSummary> renderAnimation(const AnimationRenderOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    const bool video = isVideoPath(options.output);
    std::error_code ec;
    if (video) {
        const fs::path parent =
            fs::path(options.output).has_parent_path() ? fs::path(options.output).parent_path() : ".";
        if (!fs::is_directory(parent, ec))
            return makeError(options.output + ": directory " + parent.string() + " does not exist");
        if (!options.audioPath.empty() && !fs::is_regular_file(options.audioPath, ec))
            return makeError(options.audioPath + ": no such audio file");
    } else {
        fs::create_directories(options.output, ec);
        if (!fs::is_directory(options.output, ec)) return makeError(options.output + ": cannot create the directory");
    }
    FaceRenderer own;
    auto setup = givenOrOwnFaceRenderer(
        options.faceRenderer, own, [&] { return loadDefaultHead(options.zonesPath); }, options.validation);
    if (!setup) return setup.error();
    Renderer& renderer = *(*setup)->renderer;

    const int frameCount = options.animation.frameCount();
    const int tileW = options.render.width, tileH = options.render.height;
    const int outW = options.layout == Layout::SideBySide ? 2 * tileW : tileW;
    // What an interrupted run into the same place left behind goes first.
    if (video)
        removeStaleTemporaries(options.output, options.audioPath);
    else
        removeStaleTemporariesIn(options.output, isFrameFileName);
    const std::string tmpVideo = video ? temporaryPath(options.output, "mp4") : std::string();
    FfmpegPipe ffmpeg;
    if (video)
        if (auto st = ffmpeg.open(options, outW, tileH, tmpVideo); !st) return st.error();

    FrameQueue queue;
    std::thread writer([&] {
        for (;;) {
            std::pair<int, Image> item;
            {
                std::unique_lock lock(queue.mutex);
                queue.changed.wait(lock, [&] { return !queue.frames.empty() || queue.finished; });
                if (queue.frames.empty()) return;
                item = std::move(queue.frames.front());
                queue.frames.pop_front();
            }
            queue.changed.notify_all();
            Status st;
            if (video) {
                st = ffmpeg.write(item.second.rgba.data(), item.second.rgba.size());
            } else {
                char name[32];
                std::snprintf(name, sizeof name, "frame_%05d.png", item.first);
                st = writePng(item.second, (fs::path(options.output) / name).string());
            }
            if (!st) {
                std::lock_guard lock(queue.mutex);
                queue.failed = true;
                queue.error = st.error();
                queue.finished = true;
                queue.frames.clear();
                queue.changed.notify_all();
                return;
            }
        }
    });
    const auto start = std::chrono::steady_clock::now();
    Status renderStatus;
    // Batches of frames go to the GPU in one submission each (Renderer::renderFrames).
    constexpr int kBatch = 8;
    for (int first = 0; first < frameCount && renderStatus.ok(); first += kBatch) {
        const int count = std::min(kBatch, frameCount - first);
        std::vector<FapFrame> frames;
        for (int f = first; f < first + count; ++f) {
            const double t = options.animation.frameTime(f);
            frames.push_back(options.frames ? options.frames(t) : options.animation.evaluate(t));
        }
        std::vector<Image> images;
        if (options.layout == Layout::SideBySide) {
            // Both views of a frame from one deformation.
            std::array<RenderOptions, 2> views{options.render, options.render};
            views[0].view = View::Front;
            views[1].view = View::Profile;
            auto both = renderer.renderFrameViews(frames, views);
            if (!both) {
                renderStatus = both.error();
                break;
            }
            for (int i = 0; i < count; ++i) {
                const Image& front = both.value()[size_t(i) * 2];
                const Image& profile = both.value()[size_t(i) * 2 + 1];
                Image out;
                out.width = outW;
                out.height = tileH;
                out.rgba.resize(size_t(outW) * tileH * 4);
                for (int y = 0; y < tileH; ++y) {
                    std::memcpy(&out.rgba[size_t(y) * outW * 4], &front.rgba[size_t(y) * tileW * 4], size_t(tileW) * 4);
                    std::memcpy(&out.rgba[(size_t(y) * outW + tileW) * 4], &profile.rgba[size_t(y) * tileW * 4],
                                size_t(tileW) * 4);
                }
                images.push_back(std::move(out));
            }
        } else {
            auto a = renderer.renderFrames(frames, options.render);
            if (!a) {
                renderStatus = a.error();
                break;
            }
            images = std::move(a.value());
        }
        if (options.overlay)
            for (int i = 0; i < count; ++i)
                options.overlay(first + i, options.animation.frameTime(first + i), images[size_t(i)]);
        for (int i = 0; i < count; ++i) {
            {
                std::unique_lock lock(queue.mutex);
                queue.changed.wait(lock, [&] { return queue.frames.size() < FrameQueue::kCapacity || queue.failed; });
                if (queue.failed) break;
                queue.frames.emplace_back(first + i, std::move(images[size_t(i)]));
            }
            queue.changed.notify_all();
        }
        if (queue.failed) break;
        if (options.onProgress)
            options.onProgress({first + count, frameCount,
                                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()});
    }
    {
        std::lock_guard lock(queue.mutex);
        queue.finished = true;
    }
    queue.changed.notify_all();
    writer.join();
    if (!renderStatus.ok() || queue.failed) {
        if (video) {
            (void)ffmpeg.close();
            fs::remove(tmpVideo, ec);
        }
        return renderStatus.ok() ? queue.error : renderStatus.error();
    }
    if (video) {
        if (auto st = ffmpeg.close(); !st) {
            fs::remove(tmpVideo, ec);
            return st.error();
        }
        fs::rename(tmpVideo, options.output, ec);
        if (ec) {
            fs::remove(tmpVideo, ec);
            return makeError(options.output + ": cannot move the finished video into place");
        }
    }
    AnimationRenderSummary summary;
    summary.deviceName = renderer.deviceName();
    summary.frames = frameCount;
    summary.fps = options.animation.fps;
    summary.wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    summary.realTimeFactor = summary.wallS > 0 ? (frameCount / options.animation.fps) / summary.wallS : 0.0;
    summary.output = options.output;
    if (!renderer.validationMessages().empty())
        return makeError("Vulkan validation: " + renderer.validationMessages().front());
    return summary;
}

}  // namespace labbra
