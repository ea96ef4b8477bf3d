// The pixel reader of lipreading.h. It classifies each pixel by colour alone (lips are redder than
// skin in chromaticity, teeth are bright and unsaturated, the cavity is dark), then reads the mouth
// column by column: the first run of lip pixels from the top is the upper lip, the last the lower
// lip, and what lies between them is the opening (teeth, cavity, tongue and gums). In profile it
// reads the silhouette against the backdrop: how far the lips stand forward of the nose tip.
#include <algorithm>
#include <cmath>
#include <vector>

#include "labbra/apps/lipreading.h"

namespace labbra {

namespace {

struct Pixel {
    float r, g, b;
};

Pixel pixelAt(const Image& image, int x, int y) {
    const uint8_t* p = &image.rgba[(size_t(y) * size_t(image.width) + size_t(x)) * 4];
    return {float(p[0]), float(p[1]), float(p[2])};
}

float luma(const Pixel& p) { return 0.299f * p.r + 0.587f * p.g + 0.114f * p.b; }

// Lips (and the red of the inner mouth) against skin: chromaticity r - g is ~0.23 on the lips,
// ~0.10 on the skin and the cheeks' blush, ~0.02 on the teeth; independent of the light's strength.
bool isLipColoured(const Pixel& p) {
    const float sum = p.r + p.g + p.b;
    if (sum < 45.f) return false;  // too dark to have a colour
    return (p.r - p.g) / sum >= 0.16f;
}

bool isTooth(const Pixel& p, float skinLuma) {
    const float hi = std::max({p.r, p.g, p.b}), lo = std::min({p.r, p.g, p.b});
    return hi > 0.f && (hi - lo) < 0.2f * hi && luma(p) > 0.45f * skinLuma;
}

bool isDark(const Pixel& p, float skinLuma) { return luma(p) < 0.3f * skinLuma; }

// The median of a list (0 when empty).
float median(std::vector<float> v) {
    if (v.empty()) return 0.f;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}

struct Box {
    int x0, y0, x1, y1;  // [x0, x1) x [y0, y1)
};

Box searchBox(const Image& image, const MouthSearch& s) {
    auto clampX = [&](float f) { return std::clamp(int(std::lround(f * float(image.width))), 0, image.width); };
    auto clampY = [&](float f) { return std::clamp(int(std::lround(f * float(image.height))), 0, image.height); };
    return {clampX(s.x0), clampY(s.y0), clampX(s.x1), clampY(s.y1)};
}

// The largest 4-connected component of lip-coloured pixels in a box, and its bounding box.
struct Component {
    int pixels = 0;
    Box box{0, 0, 0, 0};
};
Component largestLipComponent(const Image& image, const Box& box) {
    const int w = box.x1 - box.x0, h = box.y1 - box.y0;
    std::vector<uint8_t> state(size_t(std::max(w, 0)) * size_t(std::max(h, 0)), 0);  // 0 unseen, 1 lip, 2 done
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            state[size_t(y) * size_t(w) + size_t(x)] = isLipColoured(pixelAt(image, box.x0 + x, box.y0 + y));
    Component best;
    std::vector<int> stack;
    for (int start = 0; start < w * h; ++start) {
        if (state[size_t(start)] != 1) continue;
        Component c;
        c.box = {w, h, -1, -1};
        stack.assign(1, start);
        state[size_t(start)] = 2;
        while (!stack.empty()) {
            const int i = stack.back();
            stack.pop_back();
            const int x = i % w, y = i / w;
            ++c.pixels;
            c.box = {std::min(c.box.x0, x), std::min(c.box.y0, y), std::max(c.box.x1, x + 1),
                     std::max(c.box.y1, y + 1)};
            const int next[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
            for (const auto& d : next) {
                const int nx = x + d[0], ny = y + d[1];
                if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
                uint8_t& s = state[size_t(ny) * size_t(w) + size_t(nx)];
                if (s == 1) {
                    s = 2;
                    stack.push_back(ny * w + nx);
                }
            }
        }
        if (c.pixels > best.pixels) best = c;
    }
    best.box = {best.box.x0 + box.x0, best.box.y0 + box.y0, best.box.x1 + box.x0, best.box.y1 + box.y0};
    return best;
}

// The skin's brightness: the median luma of a band just above the box (the upper-lip skin).
float skinLumaAbove(const Image& image, const Box& lips) {
    std::vector<float> values;
    const int band = std::max(2, (lips.y1 - lips.y0) / 2);
    for (int y = std::max(0, lips.y0 - 2 * band); y < std::max(0, lips.y0 - band); ++y)
        for (int x = lips.x0; x < lips.x1; ++x) values.push_back(luma(pixelAt(image, x, y)));
    return values.empty() ? 180.f : std::max(median(values), 20.f);
}

bool isBackground(const Pixel& p, const std::array<uint8_t, 3>& bg) {
    return std::fabs(p.r - bg[0]) <= 10.f && std::fabs(p.g - bg[1]) <= 10.f && std::fabs(p.b - bg[2]) <= 10.f;
}

// The silhouette's front (largest x of a face pixel) of each row; -1 where the row is backdrop.
std::vector<int> silhouetteFront(const Image& image, const std::array<uint8_t, 3>& bg) {
    std::vector<int> front(size_t(image.height), -1);
    for (int y = 0; y < image.height; ++y)
        for (int x = image.width - 1; x >= 0; --x)
            if (!isBackground(pixelAt(image, x, y), bg)) {
                front[size_t(y)] = x;
                break;
            }
    return front;
}

Result<MouthReference> locateFront(const Image& image, const MouthSearch& search) {
    const Box box = searchBox(image, search);
    const Component lips = largestLipComponent(image, box);
    const int minPixels = std::max(6, (box.x1 - box.x0) * (box.y1 - box.y0) / 400);
    if (lips.pixels < minPixels) return makeError("lip reader: no lips found in the neutral front frame");
    MouthReference ref;
    ref.view = ReaderView::Front;
    const float width = float(lips.box.x1 - lips.box.x0);
    ref.scalePx = width;
    ref.centreX = 0.5f * float(lips.box.x0 + lips.box.x1);
    ref.skinLuma = skinLumaAbove(image, lips.box);
    // The frames are read in a box around the lips at rest, wide enough for a spread mouth and
    // deep enough for the jaw's full opening, stopping short of the nostrils.
    ref.x0 = std::max(0, int(std::floor(ref.centreX - 0.8f * width)));
    ref.x1 = std::min(image.width, int(std::ceil(ref.centreX + 0.8f * width)));
    ref.y0 = std::max(0, int(std::floor(float(lips.box.y0) - 0.15f * width)));
    ref.y1 = std::min(image.height, int(std::ceil(float(lips.box.y1) + 0.9f * width)));
    return ref;
}

Result<MouthReference> locateProfile(const Image& image, const MouthSearch& search) {
    MouthReference ref;
    ref.view = ReaderView::Profile;
    const uint8_t* corner = &image.rgba[0];
    ref.background = {corner[0], corner[1], corner[2]};
    const std::vector<int> front = silhouetteFront(image, ref.background);
    const Box box = searchBox(image, search);
    // The nose tip: the most forward point of the silhouette above the search box's middle.
    int noseX = -1, noseY = -1;
    for (int y = box.y0; y < (box.y0 + box.y1) / 2; ++y)
        if (front[size_t(y)] > noseX) noseX = front[size_t(y)], noseY = y;
    if (noseX < 0) return makeError("lip reader: no face silhouette in the neutral profile frame");
    // The lips: lip-coloured pixels below the nose, near the silhouette's front.
    const int reach = std::max(4, image.height / 10);
    const Box lipsBox{std::max(0, noseX - reach), noseY + 1, std::min(image.width, noseX + 2),
                      std::min(image.height, box.y1)};
    const Component lips = largestLipComponent(image, lipsBox);
    if (lips.pixels < 4) return makeError("lip reader: no lips found in the neutral profile frame");
    ref.scalePx = float(std::max(1, lips.box.y1 - noseY));
    ref.centreX = float(noseX);
    ref.skinLuma = 180.f;
    ref.x0 = std::max(0, noseX - reach);
    ref.x1 = std::min(image.width, noseX + reach / 2);
    ref.y0 = noseY;  // the nose tip's row: the vertical origin of the profile features
    ref.y1 = std::min(image.height, int(std::ceil(float(lips.box.y1) + 0.6f * ref.scalePx)));
    return ref;
}

std::vector<float> readFront(const Image& image, const MouthReference& ref) {
    std::vector<float> f(kFrontFeatureNames.size(), 0.f);
    const float s = ref.scalePx, s2 = s * s;
    int minX = ref.x1, maxX = ref.x0 - 1;
    std::vector<float> outerH, openH, upperT, lowerT;
    int lipArea = 0, openColumns = 0, openArea = 0, upperTeeth = 0, lowerTeeth = 0, dark = 0, innerRed = 0;
    // Columns of the central band (a fifth of the lip width either side of the centre) give the
    // heights; every column gives the areas and the widths.
    std::vector<std::pair<int, int>> runs;  // [start, end) of lip runs in a column
    for (int x = ref.x0; x < ref.x1; ++x) {
        runs.clear();
        int runStart = -1, lipInColumn = 0;
        for (int y = ref.y0; y <= ref.y1; ++y) {
            const bool lip = y < ref.y1 && isLipColoured(pixelAt(image, x, y));
            lipInColumn += lip;
            if (lip && runStart < 0) runStart = y;
            if (!lip && runStart >= 0) {
                runs.push_back({runStart, y});
                runStart = -1;
            }
        }
        lipArea += lipInColumn;
        if (lipInColumn >= 2) minX = std::min(minX, x), maxX = std::max(maxX, x);
        if (runs.empty()) continue;
        const bool central = std::fabs(float(x) + 0.5f - ref.centreX) <= 0.2f * s;
        const auto upper = runs.front(), lower = runs.back();
        const int gap = runs.size() >= 2 ? lower.first - upper.second : 0;
        if (central) {
            outerH.push_back(float(lower.second - upper.first));
            openH.push_back(float(gap));
            upperT.push_back(float(upper.second - upper.first));
            lowerT.push_back(runs.size() >= 2 ? float(lower.second - lower.first) : 0.f);
        }
        if (gap <= 0) continue;
        ++openColumns;
        openArea += gap;
        const float middle = 0.5f * float(upper.second + lower.first);
        for (int y = upper.second; y < lower.first; ++y) {
            const Pixel p = pixelAt(image, x, y);
            if (isTooth(p, ref.skinLuma))
                (float(y) + 0.5f < middle ? upperTeeth : lowerTeeth) += 1;
            else if (isDark(p, ref.skinLuma))
                ++dark;
            else if (isLipColoured(p))
                ++innerRed;
        }
    }
    f[0] = maxX >= minX ? float(maxX - minX + 1) / s : 0.f;
    f[1] = median(outerH) / s;
    f[2] = median(openH) / s;
    f[3] = float(openColumns) / s;
    f[4] = float(openArea) / s2;
    f[5] = median(upperT) / s;
    f[6] = median(lowerT) / s;
    f[7] = float(upperTeeth) / s2;
    f[8] = float(lowerTeeth) / s2;
    f[9] = float(dark) / s2;
    f[10] = float(innerRed) / s2;
    f[11] = float(lipArea) / s2;
    return f;
}

std::vector<float> readProfile(const Image& image, const MouthReference& ref) {
    std::vector<float> f(kProfileFeatureNames.size(), 0.f);
    const float s = ref.scalePx;
    const float noseX = ref.centreX, noseY = float(ref.y0);
    // Lip-coloured pixels in the region, by row; the rows with lips span the upper and lower lip.
    int top = -1, bottom = -1;
    std::vector<int> lipRows(size_t(std::max(0, ref.y1 - ref.y0)), 0);
    const int rowStart = ref.y0 + 1;
    for (int y = rowStart; y < ref.y1; ++y) {
        int count = 0;
        for (int x = ref.x0; x < ref.x1; ++x) count += isLipColoured(pixelAt(image, x, y));
        lipRows[size_t(y - ref.y0)] = count;
        if (count > 0) {
            if (top < 0) top = y;
            bottom = y;
        }
    }
    if (top < 0) return f;
    std::vector<int> front(size_t(image.height), -1);
    for (int y = top; y <= bottom; ++y)
        for (int x = image.width - 1; x >= 0; --x)
            if (!isBackground(pixelAt(image, x, y), ref.background)) {
                front[size_t(y)] = x;
                break;
            }
    // Between the lips the silhouette steps back (or the lips part): the row of the deepest
    // point in the middle of the lip rows splits upper from lower lip.
    const int third = std::max(1, (bottom - top) / 3);
    int split = (top + bottom) / 2, deepest = image.width;
    for (int y = top + third; y <= bottom - third; ++y)
        if (front[size_t(y)] < deepest) deepest = front[size_t(y)], split = y;
    int upperFront = -1, lowerFront = -1, openRows = 0;
    for (int y = top; y <= bottom; ++y) {
        (y <= split ? upperFront : lowerFront) = std::max(y <= split ? upperFront : lowerFront, front[size_t(y)]);
        openRows += lipRows[size_t(y - ref.y0)] == 0;
    }
    if (lowerFront < 0) lowerFront = upperFront;
    f[0] = (float(upperFront) - noseX) / s;
    f[1] = (float(lowerFront) - noseX) / s;
    f[2] = (float(top) - noseY) / s;
    f[3] = (float(bottom + 1) - noseY) / s;
    f[4] = float(openRows) / s;
    f[5] = (float(std::min(upperFront, lowerFront)) - float(deepest)) / s;
    return f;
}

}  // namespace

Result<MouthReference> locateMouth(const Image& neutral, ReaderView view, const MouthSearch& search) {
    if (neutral.width <= 8 || neutral.height <= 8 ||
        neutral.rgba.size() != size_t(neutral.width) * size_t(neutral.height) * 4)
        return makeError("lip reader: the neutral frame is not an RGBA image of at least 9x9 pixels");
    if (!(search.x0 >= 0 && search.x0 < search.x1 && search.x1 <= 1 && search.y0 >= 0 && search.y0 < search.y1 &&
          search.y1 <= 1))
        return makeError("lip reader: the mouth search box must lie within [0, 1] with x0 < x1 and y0 < y1");
    return view == ReaderView::Front ? locateFront(neutral, search) : locateProfile(neutral, search);
}

std::vector<float> readMouth(const Image& frame, const MouthReference& reference) {
    if (frame.rgba.size() != size_t(frame.width) * size_t(frame.height) * 4 || reference.x1 > frame.width ||
        reference.y1 > frame.height)
        return std::vector<float>(
            reference.view == ReaderView::Front ? kFrontFeatureNames.size() : kProfileFeatureNames.size(), 0.f);
    return reference.view == ReaderView::Front ? readFront(frame, reference) : readProfile(frame, reference);
}

}  // namespace labbra
