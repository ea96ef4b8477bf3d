// Files in and out. Outputs are written atomically: a temporary file in the destination directory,
// flushed, then renamed over the destination, so a reader never sees a half-written file and a
// failed write leaves nothing behind. Errors name the path.
#pragma once

#include <string>
#include <string_view>

#include "labbra/util/result.h"

namespace labbra {

Status writeFileAtomically(const std::string& path, std::string_view bytes);
Result<std::string> readFile(const std::string& path);

// Every temporary this library makes for an output is a hidden file beside it, named after it:
// ".NAME.tmp-XXXXXX" (an atomic write) or ".NAME.tmp.EXT" (a file being produced by another
// program, e.g. the video ffmpeg encodes). temporaryPath gives the second kind.
std::string temporaryPath(const std::string& output, std::string_view extension);

// Removes what an interrupted run (a crash, kill -9) left behind of `output`'s temporaries, and of
// the temporaries' own atomic writes; nothing else in the directory is touched. Each operation
// calls it for its outputs before writing them; `inUse` names a temporary the caller made for this
// run (say's audio track, handed on to the video encoder), which stays. Returns the number removed.
int removeStaleTemporaries(const std::string& output, const std::string& inUse = "");
// The same for a folder of outputs whose names `isOutput` accepts (a PNG sequence).
int removeStaleTemporariesIn(const std::string& directory, bool (*isOutput)(std::string_view name));

}  // namespace labbra
