// Binary data files embedded in the library at build time (engine/CMakeLists.txt assembles them
// with .incbin), found by their path under engine/data/, e.g. "ict_head/neutral.bin". A program
// linking labbra needs no data folder.
#pragma once

#include <optional>
#include <string_view>

namespace labbra::embedded {

std::optional<std::string_view> dataFile(std::string_view relativePath);

}  // namespace labbra::embedded
