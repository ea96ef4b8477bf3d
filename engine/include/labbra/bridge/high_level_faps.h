// The high-level FAP shapes of a face (engine/data/default_head/high_level.json for the default
// head): a viseme may name an Italian phone, whose lip target is converted to FAPs on the face.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/mpeg4/high_level.h"
#include "labbra/speech/articulation.h"
#include "labbra/util/result.h"

namespace labbra {

// Parses the high-level FAP file for a face; visemes that name a phone are converted with the
// face's geometry (articulationToFaps, with the labiodental contact). Errors name the JSON path.
Result<HighLevelFaps> parseHighLevelFaps(std::string_view json, std::string_view sourceName, const Face& face,
                                         const DeformRig& rig, const std::vector<PhoneTarget>& targets);
// The default head's (embedded) file.
Result<HighLevelFaps> defaultHighLevelFaps(const Face& face, const DeformRig& rig);

// An animation file for this face: an MPEG-4 .fap stream (FAP 1 and 2 resolved through the face's
// high-level shapes, fapStreamAnimation) or the engine's own JSON (parseAnimation), by extension.
// Errors name the file.
Result<FapAnimation> loadAnimationFile(const std::string& path, const Face& face, const DeformRig& rig);

}  // namespace labbra
