// The talking head: Italian text (through Festival) or a recording with its phone alignment ->
// coarticulated lips -> FAPs on the default head, eyes and head kept alive -> an MP4 with the voice
// in sync. The operation behind `labbra say`.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "labbra/apps/pose.h"
#include "labbra/bridge/blendshape_drive.h"
#include "labbra/bridge/speech_faps.h"
#include "labbra/gpu/render.h"
#include "labbra/interop/face_source.h"
#include "labbra/media/video.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/speech/aligner.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/festival.h"
#include "labbra/speech/speech.h"

namespace labbra {

enum class Captions : uint8_t { None, Phones, Words };

struct SayOptions {
    // What to say: UTF-8 text through Festival; a recording and its phone alignment; or a
    // recording and its text (the transcript), aligned here (aligner.h).
    std::string text;
    std::string textSource = "text";  // names the text in errors (a file name, "stdin")
    std::string alignAudioPath;       // WAV (any PCM or float format)
    std::string alignPath;            // .segs, .pho, .lab or .TextGrid
    std::string recordingPath;        // WAV: a recording of `text`, aligned with Festival's rendition
    AlignerOptions aligner;
    FestivalOptions festival;
    CoarticulationOptions coarticulation;
    LivelinessOptions liveliness;
    bool still = false;  // no blinks, no head motion
    FaceSource face;     // default: the default head; or a glTF head and its description
    // What moves the lips and lids: the FAP rig, or the head's own ARKit blendshapes (a game
    // avatar animated as its engine would animate it; blendshape_drive.h).
    FaceDrive drive = FaceDrive::Faps;
    BlendshapeDriveOptions blendshapes;
    std::string weightsPath;  // with drive Arkit: the per-frame weights, .json or .csv

    double fps = 25.0;
    RenderOptions render;            // size, view, lighting
    Layout layout = Layout::Single;  // Single (render.view) or SideBySide (front and profile)
    std::string output;              // .mp4, or a directory for PNG frames
    std::string fapPath;             // optional MPEG-4 .fap stream
    std::string tracksPath;          // optional CSV: time, phone, LH LW UP LP UL LL JAW
    std::string wavPath;             // optional copy of the audio
    std::string textGridPath;        // optional Praat TextGrid of the phones and words
    double slow = 1.0;               // playback at this fraction of speed (0.1-1), pitch kept
    Captions captions = Captions::None;
    bool validation = false;
    std::string ffmpegPath = "ffmpeg";
    int encoderThreads = 0;  // x264 threads; 0: ffmpeg's choice. Fixed, the MP4 is the same on any machine
    std::function<void(const RenderProgress&)> onProgress;
    bool isValidSpeech(std::string* why) const;  // what prepareSpeech needs (no outputs)
    bool isValid(std::string* why) const;
};

// An utterance before it is rendered: the audio, its phones, the articulatory trajectories and
// the FAP frames on a face at options.fps (eyes and head included).
struct Speech {
    Audio audio;
    Alignment alignment;
    std::vector<double> phoneConfidence;  // a recording aligned here: the aligner's, per phone
    double alignmentMatch = 0;            // and its overall match (AlignedSpeech::match)
    int unsurePhones = 0;
    ArticulatoryTrajectory trajectory;
    Liveliness liveliness;
    std::optional<BlendshapeDrive> drive;  // options.drive Arkit: the head's blendshape solve
    SpeechFrames frames;
    std::vector<std::string> warnings;
    int utterances = 0;
};
// Steps 1-3 of say(), for callers that want the animation without the video (glTF export, a
// game driving its own renderer). With `festival` null a Festival process is started for the call.
// With options.drive Arkit, `rig` must carry the face's morph targets (addMorphTargets).
Result<Speech> prepareSpeech(const SayOptions& options, const Face& face, const DeformRig& rig,
                             Festival* festival = nullptr);

struct SaySummary {
    std::string deviceName;
    int utterances = 0;
    int phones = 0;
    int frames = 0;
    double audioS = 0;
    double videoS = 0;
    double wallS = 0;
    std::vector<std::string> warnings;    // replaced characters
    std::vector<std::string> written;     // the files written
    Alignment alignment;                  // the phones (and words) on the audio's clock
    std::vector<double> phoneConfidence;  // a recording aligned here: per phone
    double alignmentMatch = 0;
    int unsurePhones = 0;
    double fps = 0;
    std::string briefReport() const;  // what was said and the files written
};

// With `festival` null, a Festival process is started for this call (and stopped after it); with
// `faceRenderer` null, the default head and a renderer are built for it (a batch keeps one of each).
Result<SaySummary> say(const SayOptions& options, Festival* festival = nullptr, FaceRenderer* faceRenderer = nullptr);

}  // namespace labbra
