// libFuzzer target over every parser of outside data (tests/fuzz/parse_any.h).
#include "parse_any.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    labbra::fuzz::parseAny(data, size);
    return 0;
}
