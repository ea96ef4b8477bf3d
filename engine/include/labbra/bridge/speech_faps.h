// Speech on a face: the coarticulated articulation of each instant (labbra/speech/coarticulation.h)
// converted to the face's lip, jaw and tongue FAPs (labbra/bridge/articulation_faps.h), with the
// eyes and head kept alive. Everything here is a pure function of time.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "labbra/bridge/blendshape_drive.h"
#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/speech/articulation.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/util/result.h"

namespace labbra {

// Blinks and small head motion, seeded and a pure function of time.
struct LivelinessOptions {
    bool blinks = true;
    bool headMotion = true;
    uint32_t seed = 1;
    double meanBlinkIntervalS = 3.6;  // adults blink every 2-6 s in conversation
    bool isValid(std::string* why) const;
};

class Liveliness {
public:
    static Liveliness make(double durationS, const LivelinessOptions& options);
    // Adds the eyelid (19-22) and head (48-50) FAPs at time t.
    void apply(double timeS, FapFrame& frame) const;
    // The parts of apply: how closed the eyes are at time t (0 open .. 1 closed; 0 without
    // blinks), and the head's FAPs alone (a head that blinks through its own blendshapes).
    double blinkClosure(double timeS) const;
    void applyHead(double timeS, FapFrame& frame) const;
    const std::vector<double>& blinkTimes() const { return blinks_; }

private:
    LivelinessOptions options_;
    std::vector<double> blinks_;      // start of each blink (s)
    std::array<double, 9> phases_{};  // head motion: three sinusoids per axis
};

// Speech on a face: the articulation of each instant converted to that face's lip and jaw FAPs
// (articulation.h), plus liveliness.
struct SpeechFrames {
    double fps = 25.0;
    std::vector<FapFrame> faps;  // frame i at i / fps
    std::vector<ArticulatoryState> articulation;
};
// The FAPs of one instant, as speechFrames computes each frame (a pure function of time). With a
// blendshape drive (`drive`, and a rig with the face's morph targets: addMorphTargets), the lips
// and the blinks are the head's own ARKit blendshapes (FapFrame::morphWeights) and the FAPs
// carry the tongue and the head's motion; without one, the lips are FAPs.
Result<FapFrame> speechFapsAt(const Face& face, const DeformRig& rig, const ArticulatoryTrajectory& trajectory,
                              const Liveliness* liveliness, double timeS, const BlendshapeDrive* drive = nullptr);
Result<SpeechFrames> speechFrames(const Face& face, const DeformRig& rig, const ArticulatoryTrajectory& trajectory,
                                  const Liveliness* liveliness, double fps, double durationS,
                                  const BlendshapeDrive* drive = nullptr);

// The tracks CSV (time_s, frame, phone, then the seven parameters in mm).
std::string tracksCsv(const ArticulatoryTrajectory& trajectory, const SpeechFrames& frames);

}  // namespace labbra
