// Checking an Options struct (CODE_STYLE.md: every Options has isValid(std::string* why)).
// Private to the engine.
#pragma once

#include <string>

namespace labbra {

// The answer of isValid when a requirement fails: says why (when the caller asked) and is false.
//   if (fps <= 0) return invalid(why, "fps must be positive");
inline bool invalid(std::string* why, std::string message) {
    if (why) *why = std::move(message);
    return false;
}

}  // namespace labbra
