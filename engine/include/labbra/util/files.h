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

}  // namespace labbra
