// Captions burnt into video frames (`labbra say --captions`).
#pragma once

#include <string>
#include <string_view>

#include "labbra/util/image.h"

namespace labbra {

// ASCII for the caption font: accented vowels as Italian writes them without accents (perché ->
// perche').
std::string captionAscii(std::string_view utf8);

// Draws a caption centred near the bottom of the image: a dark band, then the text in white with
// the current phone in yellow. The font is stb_easy_font's (axis-aligned quads), scaled.
void drawCaption(Image& img, const std::string& before, const std::string& current, const std::string& after);

}  // namespace labbra
