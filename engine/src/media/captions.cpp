// Captions burnt into video frames (`labbra say --captions`).
#include "media/captions.h"

#include <algorithm>

#include "media/image_draw.h"

namespace labbra {

// ASCII for the caption font: accented vowels as Italian writes them without accents (perché ->
// perche').
std::string captionAscii(std::string_view utf8) {
    std::string out;
    for (size_t i = 0; i < utf8.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(utf8[i]);
        if (c < 0x80) {
            out += static_cast<char>(c);
            continue;
        }
        if ((c & 0xE0) == 0xC0 && i + 1 < utf8.size()) {
            const unsigned cp = ((c & 0x1Fu) << 6) | (static_cast<unsigned char>(utf8[i + 1]) & 0x3Fu);
            ++i;
            static constexpr const char* base = "AAAAAAACEEEEIIIIDNOOOOOxOUUUUYTsaaaaaaaceeeeiiiidnooooo/ouuuuyty";
            if (cp >= 0xC0 && cp <= 0xFF) {
                out += base[cp - 0xC0];
                if ((cp >= 0xC0 && cp <= 0xC1) || (cp >= 0xC8 && cp <= 0xC9) || (cp >= 0xCC && cp <= 0xCD) ||
                    (cp >= 0xD2 && cp <= 0xD3) || (cp >= 0xD9 && cp <= 0xDA) || (cp >= 0xE0 && cp <= 0xE1) ||
                    (cp >= 0xE8 && cp <= 0xE9) || (cp >= 0xEC && cp <= 0xED) || (cp >= 0xF2 && cp <= 0xF3) ||
                    (cp >= 0xF9 && cp <= 0xFA))
                    out += '\'';
                continue;
            }
        }
        while (i + 1 < utf8.size() && (static_cast<unsigned char>(utf8[i + 1]) & 0xC0) == 0x80) ++i;
        out += '?';
    }
    return out;
}

// Draws a caption centred near the bottom of the image: a dark band, then the text in white with
// the current phone in yellow. The font is stb_easy_font's (axis-aligned quads), scaled.
void drawCaption(Image& img, const std::string& before, const std::string& current, const std::string& after) {
    const std::string all = before + current + after;
    if (all.empty()) return;
    const int scale = std::max(1, img.height / 160);
    const int textW = textWidth(all, scale), textH = 12 * scale;
    const int x0 = std::max(0, (img.width - textW) / 2), y0 = img.height - textH - 4 * scale;
    fillRect(img, x0 - 4 * scale, y0 - 3 * scale, x0 + textW + 4 * scale, y0 + textH + scale, {0, 0, 0}, 150);
    int penX = drawText(img, x0, y0, before, {255, 255, 255}, scale);
    penX = drawText(img, penX, y0, current, {255, 214, 64}, scale);
    drawText(img, penX, y0, after, {255, 255, 255}, scale);
}

}  // namespace labbra
