// The library's version (the CMake project version), recorded in the metadata it writes.
#pragma once

#include <string_view>

namespace labbra {

std::string_view labbraVersion();

}  // namespace labbra
