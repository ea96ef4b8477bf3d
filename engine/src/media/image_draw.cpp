#include "media/image_draw.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <stb/stb_easy_font.h>

namespace labbra {

void fillRect(Image& image, int x0, int y0, int x1, int y1, Rgb colour, int alpha) {
    x0 = std::max(x0, 0), y0 = std::max(y0, 0);
    x1 = std::min(x1, image.width), y1 = std::min(y1, image.height);
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            uint8_t* p = &image.rgba[(size_t(y) * size_t(image.width) + size_t(x)) * 4];
            for (size_t c = 0; c < 3; ++c)
                p[c] = static_cast<uint8_t>((p[c] * (255 - alpha) + colour[c] * alpha) / 255);
        }
}

int textWidth(std::string_view text, int scale) {
    std::string s(text);
    return stb_easy_font_width(s.data()) * scale;
}

int drawText(Image& image, int x, int y, std::string_view text, Rgb colour, int scale) {
    std::string s(text);
    if (s.empty()) return x;
    std::vector<char> buffer(s.size() * 270 + 1024);
    const int quads = stb_easy_font_print(0, 0, s.data(), nullptr, buffer.data(), int(buffer.size()));
    struct Vertex {
        float x, y, z;
        unsigned char c[4];
    };
    const Vertex* v = reinterpret_cast<const Vertex*>(buffer.data());
    for (int q = 0; q < quads; ++q) {
        const int qx0 = x + int(std::lround(v[4 * q].x * float(scale))),
                  qy0 = y + int(std::lround(v[4 * q].y * float(scale)));
        const int qx1 = x + int(std::lround(v[4 * q + 2].x * float(scale))),
                  qy1 = y + int(std::lround(v[4 * q + 2].y * float(scale)));
        fillRect(image, qx0, qy0, qx1, qy1, colour);
    }
    return x + textWidth(s, scale);
}

}  // namespace labbra
