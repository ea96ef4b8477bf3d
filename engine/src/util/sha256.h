// SHA-256 (FIPS 180-4) for the checksums in batch metadata: a corpus builder verifies its files
// with sha256sum. Private to the engine.
#pragma once

#include <string>
#include <string_view>

namespace labbra {

// The lowercase hex digest of the bytes.
std::string sha256Hex(std::string_view bytes);

}  // namespace labbra
