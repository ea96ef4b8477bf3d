// Drawing on 8-bit RGBA images for the engine's own figures (captions, heat maps, contact
// sheets): filled rectangles and stb_easy_font text. Private to the engine.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "labbra/gpu/render.h"

namespace labbra {

using Rgb = std::array<uint8_t, 3>;

// Blends a colour over the pixels of [x0, x1) x [y0, y1) (clipped); alpha 255 replaces them.
void fillRect(Image& image, int x0, int y0, int x1, int y1, Rgb colour, int alpha = 255);
// The width in pixels of ASCII text at a scale (stb_easy_font's 12-pixel-high glyphs x scale).
int textWidth(std::string_view text, int scale);
// Draws ASCII text with its top-left corner at (x, y); returns the pen's x after it.
int drawText(Image& image, int x, int y, std::string_view text, Rgb colour, int scale);

}  // namespace labbra
