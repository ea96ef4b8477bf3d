// The ASCII MPEG-4 FAP stream (.fap) that Greta, Xface, visage and LUCIA-style players read and
// write (docs/reference/mpeg4.md section 4): a header "version name fps nframes", then per frame a mask line of
// 68 flags and a value line "frame v v ...". Values are integers in FAP units.
#pragma once

#include <array>
#include <bitset>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra {

struct FapStreamFrame {
    int number = 0;                   // as written in the file
    std::bitset<kFapCount> mask;      // bit n-1: FAP n present
    FapFrame values;                  // FAPs 3..68 (FAP units); absent ones 0
    std::array<int, 4> viseme{};      // FAP 1: select1 select2 blend def
    std::array<int, 6> expression{};  // FAP 2: select1 intensity1 select2 intensity2 init_face def
};

struct FapStream {
    std::string version = "2.1";
    std::string name = "labbra";
    double fps = 25.0;
    std::vector<FapStreamFrame> frames;
};

// Writes FAPs 3..68 of `frames` (the mask: every FAP nonzero in some frame, constant over the
// stream), values rounded to integers, frames numbered from 0.
FapStream makeFapStream(const std::vector<FapFrame>& frames, double fps, std::string name);
std::string writeFapStream(const FapStream& stream);

// Reads either the strict layout or what the known writers produce: '#' comments anywhere, CRLF,
// trailing spaces, Greta's 69-token mask, float values. Errors name the source and the line.
Result<FapStream> parseFapStream(std::string_view text, std::string_view sourceName);

}  // namespace labbra
