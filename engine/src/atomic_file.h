// Writing outputs atomically: a temporary file in the destination directory, flushed, then
// renamed over the destination. A reader never sees a half-written file, and a failed write
// leaves nothing behind.
#pragma once

#include <string>
#include <string_view>

#include "labbra/result.h"

namespace labbra {

Status writeFileAtomically(const std::string& path, std::string_view bytes);
Result<std::string> readFile(const std::string& path);

}  // namespace labbra
