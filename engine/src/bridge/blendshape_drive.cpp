// A head's own ARKit blendshapes weighted to the lip model's millimetres (blendshape_drive.h).
#include "labbra/bridge/blendshape_drive.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "labbra/bridge/articulation_faps.h"
#include "util/options.h"

namespace labbra {

std::string_view toString(FaceDrive drive) {
    return drive == FaceDrive::Arkit ? "arkit" : drive == FaceDrive::Visemes ? "visemes" : "faps";
}

std::optional<FaceDrive> parseFaceDrive(std::string_view text) {
    if (text == "faps") return FaceDrive::Faps;
    if (text == "arkit") return FaceDrive::Arkit;
    if (text == "visemes") return FaceDrive::Visemes;
    return std::nullopt;
}

std::optional<std::string> parseVisemeTargetName(std::string_view name) {
    if (const size_t dot = name.rfind('.'); dot != std::string_view::npos && dot + 2 < name.size())
        name = name.substr(dot + 1);
    std::string f;
    for (char c : name)
        if (c != '_' && c != '-' && c != ' ') f += char(std::tolower(static_cast<unsigned char>(c)));
    std::string_view rest = f;
    if (rest.starts_with("viseme"))
        rest.remove_prefix(6);
    else if (rest.size() <= 4 && std::string_view(name).substr(0, 2) == "v_")
        rest.remove_prefix(1);
    else
        return std::nullopt;
    for (std::string_view v : {"sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "I", "O", "U"}) {
        std::string lower;
        for (char c : v) lower += char(std::tolower(static_cast<unsigned char>(c)));
        if (rest == lower) return std::string(v);
    }
    return std::nullopt;
}

namespace {

constexpr std::string_view kArkitNames[] = {
    "browDownLeft",      "browDownRight",      "browInnerUp",         "browOuterUpLeft",
    "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",     "cheekSquintRight",
    "eyeBlinkLeft",      "eyeBlinkRight",      "eyeLookDownLeft",     "eyeLookDownRight",
    "eyeLookInLeft",     "eyeLookInRight",     "eyeLookOutLeft",      "eyeLookOutRight",
    "eyeLookUpLeft",     "eyeLookUpRight",     "eyeSquintLeft",       "eyeSquintRight",
    "eyeWideLeft",       "eyeWideRight",       "jawForward",          "jawLeft",
    "jawOpen",           "jawRight",           "mouthClose",          "mouthDimpleLeft",
    "mouthDimpleRight",  "mouthFrownLeft",     "mouthFrownRight",     "mouthFunnel",
    "mouthLeft",         "mouthLowerDownLeft", "mouthLowerDownRight", "mouthPressLeft",
    "mouthPressRight",   "mouthPucker",        "mouthRight",          "mouthRollLower",
    "mouthRollUpper",    "mouthShrugLower",    "mouthShrugUpper",     "mouthSmileLeft",
    "mouthSmileRight",   "mouthStretchLeft",   "mouthStretchRight",   "mouthUpperUpLeft",
    "mouthUpperUpRight", "noseSneerLeft",      "noseSneerRight",      "tongueOut"};
static_assert(std::size(kArkitNames) == 52);

std::string folded(std::string_view s) {
    std::string out;
    for (char c : s)
        if (c != '_' && c != '-' && c != ' ') out += char(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

// An ARKit name as a control and a side: "eyeBlinkLeft" is eyeBlink's left half; "mouthLeft"
// and "jawLeft" are whole shapes (the mouth or jaw moved to the left), not halves.
ArkitTargetName splitArkitName(std::string_view name) {
    for (auto [suffix, side] : {std::pair{std::string_view("Left"), 1}, {std::string_view("Right"), -1}})
        if (name.ends_with(suffix)) {
            const std::string_view stem = name.substr(0, name.size() - suffix.size());
            if (stem != "mouth" && stem != "jaw") return {std::string(stem), side};
        }
    return {std::string(name), 0};
}

const ArkitTargetName* findFolded(std::string_view foldedName) {
    static const auto table = [] {
        std::vector<std::pair<std::string, ArkitTargetName>> t;
        for (std::string_view n : kArkitNames) t.emplace_back(folded(n), splitArkitName(n));
        return t;
    }();
    for (const auto& [key, value] : table)
        if (key == foldedName) return &value;
    return nullptr;
}

}  // namespace

std::span<const std::string_view> arkitShapeNames() { return kArkitNames; }

std::optional<ArkitTargetName> parseArkitTargetName(std::string_view name) {
    // "blendShape1.jawOpen" (Maya, Blender's shape-key paths): the part after the last dot.
    // ("eyeBlink.L" keeps its dot: a side, Blender's way.)
    if (const size_t dot = name.rfind('.'); dot != std::string_view::npos && dot + 2 < name.size())
        name = name.substr(dot + 1);
    for (std::string_view prefix : {"ARKit_", "arkit_", "ARKit", "BS_", "bs_"})
        if (name.starts_with(prefix) && name.size() > prefix.size()) {
            name = name.substr(prefix.size());
            break;
        }
    if (const ArkitTargetName* whole = findFolded(folded(name))) return *whole;
    // A side as a suffix: "_L", "_r", ".L", "-R" (the kit's and Blender's conventions).
    if (name.size() > 2 &&
        (name[name.size() - 2] == '_' || name[name.size() - 2] == '-' || name[name.size() - 2] == '.')) {
        const char c = char(std::tolower(static_cast<unsigned char>(name.back())));
        if (c == 'l' || c == 'r') {
            const int side = c == 'l' ? 1 : -1;
            const std::string stem = folded(name.substr(0, name.size() - 2));
            if (const ArkitTargetName* t = findFolded(stem + (side > 0 ? "left" : "right")))
                return ArkitTargetName{t->control, side};
            // ARKit's browInnerUp and cheekPuff are single shapes; a kit may split them in halves.
            if (const ArkitTargetName* t = findFolded(stem); t && t->side == 0)
                return ArkitTargetName{t->control, side};
        }
    }
    // "browInnerUpLeft": a half of a single ARKit shape, named the ARKit way.
    for (auto [suffix, side] : {std::pair{std::string_view("left"), 1}, {std::string_view("right"), -1}}) {
        const std::string f = folded(name);
        if (f.size() > suffix.size() && f.ends_with(suffix))
            if (const ArkitTargetName* t = findFolded(f.substr(0, f.size() - suffix.size())); t && t->side == 0)
                return ArkitTargetName{t->control, side};
    }
    return std::nullopt;
}

std::optional<size_t> findMorphTarget(const Face& face, std::string_view name) {
    const auto wanted = parseArkitTargetName(name);
    const size_t count = std::min(face.morphTargets.size(), size_t(kMaxMorphTargets));
    for (size_t t = 0; t < count; ++t)
        if (face.morphTargets[t].name == name) return t;
    if (!wanted) return std::nullopt;
    // The same shape and side; else, for a half ("browInnerUpLeft"), what the face has whole
    // (ARKit's browInnerUp, cheekPuff).
    std::optional<size_t> whole;
    for (size_t t = 0; t < count; ++t) {
        const auto own = parseArkitTargetName(face.morphTargets[t].name);
        if (!own || own->control != wanted->control) continue;
        if (own->side == wanted->side) return t;
        if (own->side == 0 && !whole) whole = t;
    }
    return whole;
}

bool BlendshapeDriveOptions::isValid(std::string* why) const {
    if (!(regularisationMm2 > 0.f && regularisationMm2 <= 100.f))
        return invalid(why, "the blendshape solve's regularisation must be in (0, 100] mm^2");
    if (!(sparsityMm2 >= 0.f && sparsityMm2 <= 100.f))
        return invalid(why, "the blendshape solve's sparsity must be in [0, 100] mm^2");
    if (maxSweeps < 1 || maxSweeps > 100000)
        return invalid(why, "the blendshape solve's sweeps must be in [1, 100000]");
    return true;
}

namespace {

// The lip controls and the ridge factor of each: the shapes that open, spread and round the lips
// cost least; those that curl, press or shrug them (closures, /f v/) more; the expressive ones
// (frown, dimple) most, so that they come in only where nothing else reaches the target.
struct LipControlDef {
    std::string_view name;
    float penalty;
};
constexpr LipControlDef kLipControls[] = {
    {"jawOpen", 0.3f},        {"mouthClose", 1.f},      {"mouthFunnel", 0.6f},    {"mouthPucker", 0.6f},
    {"mouthSmile", 1.f},      {"mouthStretch", 0.8f},   {"mouthLowerDown", 0.5f}, {"mouthUpperUp", 0.5f},
    {"mouthRollLower", 1.5f}, {"mouthRollUpper", 1.5f}, {"mouthPress", 0.8f},     {"mouthShrugLower", 2.f},
    {"mouthShrugUpper", 2.f}, {"mouthFrown", 3.f},      {"mouthDimple", 3.f},
};

// The visemes as controls (the silence is the rest): the vowels and the closures, which speech
// uses most, cost least; the consonants whose shapes the lips' millimetres barely tell apart
// (DD, kk, nn, TH) more, so that they come in only where the vowels do not reach.
constexpr LipControlDef kVisemeControls[] = {
    {"aa", 0.3f}, {"E", 0.4f},  {"I", 0.4f},  {"O", 0.4f},  {"U", 0.4f},  {"PP", 0.6f}, {"FF", 0.6f},
    {"CH", 0.8f}, {"SS", 0.8f}, {"RR", 0.8f}, {"DD", 1.2f}, {"kk", 1.2f}, {"nn", 1.2f}, {"TH", 1.5f},
};

// The measured points, in BlendshapeDrive's order.
constexpr std::array<std::pair<int, int>, 9> kPointIds = {std::pair{8, 1}, {8, 2},  {8, 3}, {8, 4}, {2, 2},
                                                          {2, 3},          {9, 10}, {2, 1}, {9, 11}};
enum PointIndex { kUpper, kLower, kLeft, kRight, kInnerUpper, kInnerLower, kIncisor, kChin, kLowerIncisor };

FeaturePointId fpId(int g, int i) { return FeaturePointId{uint8_t(g), uint8_t(i)}; }

// The share of the lower lip's drop the jaw's opening carries.
constexpr double kJawCarriesLowerLip = 0.85;
// How hard /f v/ hold the lower lip at the incisors (per mm, at full labiodental weight): firmer
// made the weights swap between shape mixes from one frame to the next for a few tenths of a
// millimetre of contact (BlendshapeDrive tests: the weights' steps per mm of target).
constexpr double kContactWeight = 1.5;

}  // namespace

std::string BlendshapeDriveSummary::briefReport() const {
    std::string out = "lips driven through " + std::to_string(lipControls.size()) + " controls:";
    for (const BlendshapeControl& c : lipControls) {
        out += " " + c.name + " (";
        for (size_t k = 0; k < c.targetNames.size(); ++k) out += (k ? ", " : "") + c.targetNames[k];
        out += ")";
    }
    out += "\n";
    if (!blinkTargets.empty()) {
        out += "blinks through";
        for (const std::string& t : blinkTargets) out += " " + t;
        out += "\n";
    }
    for (const std::string& w : warnings) out += "warning: " + w + "\n";
    return out;
}

Result<BlendshapeDrive> BlendshapeDrive::make(const Face& face, const BlendshapeDriveOptions& options,
                                              BlendshapeDriveSummary* summary) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    BlendshapeDrive d;
    d.options_ = options;
    BlendshapeDriveSummary s;
    for (int p = 0; p < kPoints; ++p) {
        const auto [g, i] = kPointIds[size_t(p)];
        const bool needed = p != kIncisor && p != kChin && p != kLowerIncisor;
        if (!face.hasFeaturePoint(fpId(g, i))) {
            if (needed)
                return makeError(face.name + ": driving the lips through blendshapes needs feature point " +
                                 std::to_string(g) + "." + std::to_string(i));
            continue;
        }
        d.rest_[size_t(p)] = face.featurePoint(fpId(g, i));
    }
    d.hasIncisor_ = face.hasFeaturePoint(fpId(9, 10));
    d.hasLowerIncisor_ = face.hasFeaturePoint(fpId(9, 11));
    d.mnsMm_ = face.fapu.unitSize(FapUnit::MNS) * 1024.f;
    const float midlineX = 0.5f * (d.rest_[kLeft].x + d.rest_[kRight].x);
    const float halfWidth = 0.5f * std::fabs(d.rest_[kLeft].x - d.rest_[kRight].x);

    // The vertex of each measured point, to read the targets' displacements there.
    std::array<int64_t, kPoints> pointVertex{};
    for (int p = 0; p < kPoints; ++p) {
        const auto [g, i] = kPointIds[size_t(p)];
        pointVertex[size_t(p)] =
            face.hasFeaturePoint(fpId(g, i)) ? face.description.featurePointVertex[fpId(g, i).denseIndex()] : -1;
    }
    auto displacementAt = [&](const MorphTarget& t, int64_t vertex) {
        if (vertex < 0) return Vec3{0.f};
        auto it = std::lower_bound(t.vertices.begin(), t.vertices.end(), uint32_t(vertex));
        return it != t.vertices.end() && *it == uint32_t(vertex) ? t.deltasMm[size_t(it - t.vertices.begin())]
                                                                 : Vec3{0.f};
    };
    // Where a target moves the face: the centroid of its motion, weighted by how far each vertex goes.
    auto geometricSide = [&](const MorphTarget& t) {
        double wsum = 0, xsum = 0;
        for (size_t k = 0; k < t.vertices.size(); ++k) {
            const Vec3 dv = t.deltasMm[k];
            const double w = std::sqrt(double(dv.x) * dv.x + double(dv.y) * dv.y + double(dv.z) * dv.z);
            wsum += w;
            xsum += w * (face.mesh.positions[t.vertices[k]].x - midlineX);
        }
        if (wsum <= 0) return 0;
        const double cx = xsum / wsum;
        return std::fabs(cx) < 0.2 * halfWidth ? 0 : cx > 0 ? 1 : -1;
    };

    std::vector<std::optional<ArkitTargetName>> names;
    const bool visemes = options.drive == FaceDrive::Visemes;
    for (const MorphTarget& t : face.morphTargets) {
        if (!visemes) {
            names.push_back(parseArkitTargetName(t.name));
            continue;
        }
        auto v = parseVisemeTargetName(t.name);
        names.push_back(v ? std::optional<ArkitTargetName>(ArkitTargetName{*v, 0}) : std::nullopt);
    }
    std::vector<bool> used(face.morphTargets.size(), false);
    for (const LipControlDef& def :
         visemes ? std::span<const LipControlDef>(kVisemeControls) : std::span<const LipControlDef>(kLipControls)) {
        BlendshapeControl c;
        c.name = std::string(def.name);
        for (size_t t = 0; t < face.morphTargets.size(); ++t)
            if (names[t] && names[t]->control == def.name) {
                c.targets.push_back(uint32_t(t));
                c.targetNames.push_back(face.morphTargets[t].name);
                const int side = geometricSide(face.morphTargets[t]);
                c.geometricSides.push_back(side);
                if (names[t]->side != 0 && side != 0 && side != names[t]->side)
                    s.warnings.push_back("morph target '" + face.morphTargets[t].name + "' is named for the " +
                                         (names[t]->side > 0 ? "left" : "right") + " side but moves the " +
                                         (side > 0 ? "left (+x)" : "right (-x)") + " side of the face");
                used[t] = true;
            }
        if (c.targets.empty()) continue;
        std::array<Vec3, kPoints> at{};
        for (uint32_t t : c.targets)
            for (int p = 0; p < kPoints; ++p)
                at[size_t(p)] += displacementAt(face.morphTargets[t], pointVertex[size_t(p)]);
        if (c.name == "jawOpen") d.jawOpen_ = int(d.controls_.size());
        if (c.name == "mouthClose") d.mouthClose_ = int(d.controls_.size());
        d.controls_.push_back(std::move(c));
        d.controlPenalty_.push_back(def.penalty);
        d.perControl_.push_back(at);
    }
    if (visemes && d.controls_.size() < 3) {
        std::string listed;
        for (size_t t = 0; t < face.morphTargets.size() && t < 8; ++t)
            listed += (t ? ", " : "") + face.morphTargets[t].name;
        return makeError(
            face.name + ": " + std::to_string(d.controls_.size()) + " viseme morph targets among its " +
            std::to_string(face.morphTargets.size()) + " (" +
            (listed.empty() ? std::string("none") : listed + (face.morphTargets.size() > 8 ? ", ..." : "")) +
            "): the viseme drive needs three at least (viseme_aa, viseme_PP, viseme_O...)");
    }
    if (!visemes && d.jawOpen_ < 0) {
        std::string listed;
        for (size_t t = 0; t < face.morphTargets.size() && t < 8; ++t)
            listed += (t ? ", " : "") + face.morphTargets[t].name;
        return makeError(
            face.name + ": no jawOpen morph target among its " + std::to_string(face.morphTargets.size()) + " (" +
            (listed.empty() ? std::string("none") : listed + (face.morphTargets.size() > 8 ? ", ..." : "")) +
            "): the lips cannot be driven through ARKit blendshapes (use the FAP drive)");
    }
    for (size_t t = 0; t < face.morphTargets.size(); ++t)
        if (auto arkit = parseArkitTargetName(face.morphTargets[t].name); arkit && arkit->control == "eyeBlink") {
            d.blinkTargets_.push_back(uint32_t(t));
            s.blinkTargets.push_back(face.morphTargets[t].name);
            used[t] = true;
        }
    // The gaze's and the brows' targets.
    auto pointTargets = [&](std::initializer_list<std::pair<int, int>> points,
                            std::initializer_list<std::string_view> controls) {
        PointTargets out;
        for (auto [g, i] : points)
            out.pointVertex.push_back(
                face.hasFeaturePoint(fpId(g, i)) ? face.description.featurePointVertex[fpId(g, i).denseIndex()] : -1);
        for (size_t t = 0; t < face.morphTargets.size(); ++t) {
            const auto arkit = parseArkitTargetName(face.morphTargets[t].name);
            if (!arkit || std::find(controls.begin(), controls.end(), arkit->control) == controls.end()) continue;
            std::vector<Vec3> at;
            for (int64_t v : out.pointVertex) at.push_back(displacementAt(face.morphTargets[t], v));
            out.targets.push_back(uint32_t(t));
            out.perTarget.push_back(std::move(at));
            used[t] = true;
        }
        return out;
    };
    d.eyes_ = pointTargets({{3, 5}, {3, 6}}, {"eyeLookIn", "eyeLookOut", "eyeLookUp", "eyeLookDown"});
    // Each eyeLook target's eye (the side it moves) and direction, in the face's frame: In is
    // towards the nose, Out away from it.
    for (uint32_t t : d.eyes_.targets) {
        const auto arkit = parseArkitTargetName(face.morphTargets[t].name);
        const int side = geometricSide(face.morphTargets[t]) != 0 ? geometricSide(face.morphTargets[t]) : arkit->side;
        if (side == 0) continue;
        // The eye on that side: the pupil further along +x is the left.
        int eye = -1;
        const bool firstIsLeft = d.eyes_.pointVertex[0] >= 0 && d.eyes_.pointVertex[1] >= 0 &&
                                 face.mesh.positions[size_t(d.eyes_.pointVertex[0])].x >
                                     face.mesh.positions[size_t(d.eyes_.pointVertex[1])].x;
        eye = (side > 0) == firstIsLeft ? 0 : 1;
        if (d.eyes_.pointVertex[size_t(eye)] < 0) continue;
        EyeLook e;
        e.target = t;
        e.eye = eye;
        const std::string& c = arkit->control;
        const float outward = float(side);  // +x for the left eye, -x for the right
        e.direction = c == "eyeLookIn"    ? Vec3{-outward, 0.f, 0.f}
                      : c == "eyeLookOut" ? Vec3{outward, 0.f, 0.f}
                      : c == "eyeLookUp"  ? Vec3{0.f, 1.f, 0.f}
                                          : Vec3{0.f, -1.f, 0.f};
        const std::string pivot = side > 0 ? "eyeball_l" : "eyeball_r";
        if (auto it = face.description.pivots.find(pivot); it != face.description.pivots.end())
            e.radiusMm = length(face.mesh.positions[size_t(d.eyes_.pointVertex[size_t(eye)])] - it->second);
        d.eyeLook_.push_back(e);
    }
    d.brows_ =
        pointTargets({{4, 1}, {4, 2}, {4, 3}, {4, 4}, {4, 5}, {4, 6}}, {"browInnerUp", "browOuterUp", "browDown"});
    {
        bool raise = false, lower = false;
        for (uint32_t t : d.brows_.targets) {
            const std::string control = parseArkitTargetName(face.morphTargets[t].name)->control;
            (control == "browDown" ? lower : raise) = true;
        }
        d.brows_.replacesFaps = raise && lower;
    }
    for (const PointTargets* p : {&d.eyes_, &d.brows_})
        for (uint32_t t : p->targets) s.gazeAndBrowTargets.push_back(face.morphTargets[t].name);
    for (size_t t = 0; t < face.morphTargets.size(); ++t)
        if (!used[t]) s.ignoredTargets.push_back(face.morphTargets[t].name);
    s.lipControls = d.controls_;
    if (summary) *summary = std::move(s);
    return d;
}

ArticulatoryState BlendshapeDrive::predict(std::span<const float> weights) const {
    std::array<Vec3, kPoints> p = rest_;
    for (size_t c = 0; c < controls_.size(); ++c) {
        const float w = controls_[c].targets.empty() || controls_[c].targets[0] >= weights.size()
                            ? 0.f
                            : weights[controls_[c].targets[0]];
        for (int k = 0; k < kPoints; ++k) p[size_t(k)] += perControl_[c][size_t(k)] * w;
    }
    ArticulatoryState s;
    s[Articulator::UL] = p[kUpper].y - rest_[kUpper].y;
    s[Articulator::LL] = rest_[kLower].y - p[kLower].y;
    s[Articulator::LH] = s[Articulator::UL] + s[Articulator::LL];
    s[Articulator::LW] = (p[kLeft].x - p[kRight].x) - (rest_[kLeft].x - rest_[kRight].x);
    s[Articulator::UP] = 0.5f * ((p[kUpper].z - rest_[kUpper].z) + (p[kInnerUpper].z - rest_[kInnerUpper].z));
    // The lower lip's own protrusion, beyond the lower incisors' (measureArticulation).
    const float carried = hasLowerIncisor_ ? p[kLowerIncisor].z - rest_[kLowerIncisor].z : 0.f;
    s[Articulator::LP] = 0.5f * ((p[kLower].z - rest_[kLower].z) + (p[kInnerLower].z - rest_[kInnerLower].z)) - carried;
    s[Articulator::JAW] = rest_[kChin].y - p[kChin].y;
    return s;
}

void BlendshapeDrive::applyLips(const ArticulatoryState& target, FapFrame& frame, const JawTarget& jaw) const {
    const size_t nc = controls_.size();
    // Residuals, each linear in the control weights w: r = a . w - b, weighted by sqrt(weight).
    struct Row {
        std::vector<double> a;
        double b = 0, weight = 1;
    };
    std::vector<Row> rows;
    auto row = [&](double weight, double b, auto&& coefficient) {
        Row r;
        r.a.resize(nc);
        for (size_t c = 0; c < nc; ++c) r.a[c] = coefficient(perControl_[c]);
        r.b = b;
        r.weight = weight;
        rows.push_back(std::move(r));
    };
    const float labiodental = hasIncisor_ ? labiodentalWeight(target) : 0.f;
    const double lipWeight = 1.0 - 0.8 * labiodental;  // /f v/: the contact, not the marker data, places the lower lip
    row(1.0, target[Articulator::UL], [](const auto& d) { return double(d[kUpper].y); });
    row(lipWeight, target[Articulator::LL], [](const auto& d) { return -double(d[kLower].y); });
    row(1.0, target[Articulator::LW], [](const auto& d) { return double(d[kLeft].x) - double(d[kRight].x); });
    row(1.0, target[Articulator::UP], [](const auto& d) { return 0.5 * (double(d[kUpper].z) + d[kInnerUpper].z); });
    const double incisorShare = hasLowerIncisor_ ? 1.0 : 0.0;  // LP is the lip's own (measureArticulation)
    row(lipWeight, target[Articulator::LP], [&](const auto& d) {
        return 0.5 * (double(d[kLower].z) + d[kInnerLower].z) - incisorShare * d[kLowerIncisor].z;
    });
    // The jaw carries the lower lip, as on the FAP rig (articulationToFaps): jawOpen alone brings
    // it most of the way down, mouthLowerDown the rest. Without this the solve opens /a/ with the
    // lips alone over closed teeth (mouthLowerDown is the cheaper way to the same millimetres).
    // (A viseme carries its own jaw: no such row.)
    double carried = kJawCarriesLowerLip * std::max(0.0f, target[Articulator::LL]) * lipWeight;
    if (jawOpen_ >= 0 && jaw.raise > 0.f && hasLowerIncisor_) {
        // The consonant's own jaw: jawOpen moves the lower incisors in proportion to the lower
        // lip, so the lip it carries is cut to what the allowed incisor drop gives; the LL row
        // leaves the rest to mouthLowerDown.
        const double lipPerWeight = -double(perControl_[size_t(jawOpen_)][kLower].y),
                     incisorPerWeight = -double(perControl_[size_t(jawOpen_)][kLowerIncisor].y);
        if (lipPerWeight > 1e-6 && incisorPerWeight > 1e-6) {
            const double drop = carried / lipPerWeight * incisorPerWeight;
            const double allowed =
                (1.0 - double(jaw.raise)) * drop + double(jaw.raise) * std::min(drop, double(jaw.incisorDropMm));
            if (drop > 1e-9) carried *= allowed / drop;
        }
    }
    if (jawOpen_ >= 0) {
        Row r;
        r.a.assign(nc, 0.0);
        r.a[size_t(jawOpen_)] = -double(perControl_[size_t(jawOpen_)][kLower].y);
        r.b = carried;
        r.weight = 1.0;
        rows.push_back(std::move(r));
    }
    // The inner lips: open with the outer contour; closed lips (LH <= 0, /p b m/) stay in contact
    // as at rest, however hard the outer contour presses (the lips do not pass through each other).
    const double lh = target[Articulator::LH];
    const double closure = std::clamp(1.0 - lh / 2.0, 0.0, 1.0);
    row(0.3 + 8.0 * closure, std::max(0.0, lh) * (1.0 - closure),
        [](const auto& d) { return double(d[kInnerUpper].y) - double(d[kInnerLower].y); });
    if (labiodental > 0.f) {
        // The lower lip's inner edge under the upper incisal edge's labial face, 0.05 MNS below it
        // (as withLabiodentalContact places it on the FAP rig).
        const Vec3 lip = rest_[kInnerLower], edge = rest_[kIncisor];
        row(kContactWeight * labiodental, double(edge.z) - lip.z,
            [](const auto& d) { return double(d[kInnerLower].z); });
        row(kContactWeight * labiodental, double(edge.y) - 0.05 * mnsMm_ - lip.y,
            [](const auto& d) { return double(d[kInnerLower].y); });
    }
    // The normal equations of the weighted rows plus the ridge: H w = g.
    std::vector<double> h(nc * nc, 0.0), g(nc, 0.0);
    for (const Row& r : rows)
        for (size_t i = 0; i < nc; ++i) {
            g[i] += r.weight * r.a[i] * r.b;
            for (size_t j = 0; j < nc; ++j) h[i * nc + j] += r.weight * r.a[i] * r.a[j];
        }
    for (size_t c = 0; c < nc; ++c) {
        h[c * nc + c] += double(options_.regularisationMm2) * controlPenalty_[c];
        g[c] -= 0.5 * double(options_.sparsityMm2) * controlPenalty_[c];  // d/dw of the linear cost, halved as H's
    }
    // Projected coordinate descent from zero, in control order: weights in [0, 1], mouthClose
    // never above jawOpen (ARKit's convention: it closes lips the jaw has opened).
    std::vector<double> w(nc, 0.0);
    for (int sweep = 0; sweep < options_.maxSweeps; ++sweep) {
        double moved = 0;
        for (size_t c = 0; c < nc; ++c) {
            double num = g[c];
            for (size_t j = 0; j < nc; ++j)
                if (j != c) num -= h[c * nc + j] * w[j];
            double lo = 0.0, hi = 1.0;
            if (int(c) == mouthClose_ && jawOpen_ >= 0) hi = w[size_t(jawOpen_)];
            if (int(c) == jawOpen_ && mouthClose_ >= 0) lo = w[size_t(mouthClose_)];
            const double next = std::clamp(num / h[c * nc + c], lo, hi);
            moved = std::max(moved, std::fabs(next - w[c]));
            w[c] = next;
        }
        if (moved < 1e-7) break;
    }
    for (size_t c = 0; c < nc; ++c)
        for (uint32_t t : controls_[c].targets) frame.morphWeights[t] = float(w[c]);
}

void BlendshapeDrive::applyBlink(float closed, FapFrame& frame) const {
    for (uint32_t t : blinkTargets_) frame.morphWeights[t] = std::clamp(closed, 0.f, 1.f);
}

namespace {

// min |A w - b|^2 + ridge |w|^2 over w in [0, 1]^n, by projected coordinate descent from zero
// (a small, strictly convex problem: the same start gives the same weights).
std::vector<double> boundedLeastSquares(const std::vector<std::vector<double>>& rows, const std::vector<double>& b,
                                        size_t n, double ridge) {
    std::vector<double> h(n * n, 0.0), g(n, 0.0), w(n, 0.0);
    for (size_t r = 0; r < rows.size(); ++r)
        for (size_t i = 0; i < n; ++i) {
            g[i] += rows[r][i] * b[r];
            for (size_t j = 0; j < n; ++j) h[i * n + j] += rows[r][i] * rows[r][j];
        }
    for (size_t i = 0; i < n; ++i) h[i * n + i] += ridge;
    for (int sweep = 0; sweep < 500; ++sweep) {
        double moved = 0;
        for (size_t c = 0; c < n; ++c) {
            double num = g[c];
            for (size_t j = 0; j < n; ++j)
                if (j != c) num -= h[c * n + j] * w[j];
            const double next = std::clamp(num / h[c * n + c], 0.0, 1.0);
            moved = std::max(moved, std::fabs(next - w[c]));
            w[c] = next;
        }
        if (moved < 1e-9) break;
    }
    return w;
}

}  // namespace

void BlendshapeDrive::applyEyesAndBrows(const DeformRig& rig, const FapFrame& faps, FapFrame& out) const {
    std::vector<Vec3> positions(rig.vertexCount, Vec3{0.f}), rest(rig.vertexCount, Vec3{0.f});
    // Where the rig puts point k of `p` for FAPs [first, last] of `faps` alone, from rest.
    auto motion = [&](const PointTargets& p, int first, int last) {
        FapFrame alone;
        for (int n = first; n <= last; ++n) alone[n] = faps[n];
        const gpu::FrameData moved = makeFrameData(rig, alone), still = makeFrameData(rig, FapFrame{});
        std::vector<std::optional<Vec3>> points(p.pointVertex.size());
        for (size_t k = 0; k < p.pointVertex.size(); ++k) {
            const int64_t v = p.pointVertex[k];
            if (v < 0 || uint64_t(v) >= rig.vertexCount) continue;
            deformPositions(rig, moved, positions, uint32_t(v), uint32_t(v) + 1);
            deformPositions(rig, still, rest, uint32_t(v), uint32_t(v) + 1);
            points[k] = positions[size_t(v)] - rest[size_t(v)];
        }
        return points;
    };
    // The gaze: the eyeballs keep turning by their FAPs (a head's eyes are rotated, by the rig or
    // by the eye joints of a game avatar); eyeLook* are the lids and skin that follow the eye, as
    // ARKit's are, weighted by the angle in their direction over the eye's range (ARKit's 1: the
    // eye turned as far as it goes, taken as 30 degrees across and 25 up or down).
    if (!eyeLook_.empty()) {
        const auto pupils = motion(eyes_, 23, 26);
        for (const EyeLook& e : eyeLook_) {
            const auto& d = pupils[size_t(e.eye)];
            if (!d || e.radiusMm <= 0.f) continue;
            const float along = e.direction.x * d->x + e.direction.y * d->y;
            const float angle = std::asin(std::clamp(along / e.radiusMm, -1.f, 1.f));
            const float range = e.direction.y != 0.f ? 0.436f : 0.524f;
            out.morphWeights[e.target] = std::clamp(angle / range, 0.f, 1.f);
        }
    }
    // The brows: their points' motion up and across (the FAPs move brows in the face's plane; a
    // scan's browDown also brings them forward, which the match leaves aside), matched by the
    // targets' weights, a bounded least-squares solve.
    if (!brows_.targets.empty()) {
        const auto want = motion(brows_, 31, 38);
        // No target works against the brows: one that moves every brow point it moves the other
        // way up or down than wanted (browDown for a raise, browInnerUp for a frown) is left out,
        // so the solve never fits a raise with a raise and a frown together (AU 1+4, the brows
        // of worry). Points asked to move less than 0.05 mm up or down do not count: a squeeze
        // alone, or no motion, keeps every target.
        std::vector<bool> along(brows_.targets.size(), true);
        for (size_t t = 0; t < brows_.targets.size(); ++t) {
            bool opposes = false, agrees = false;
            for (size_t k = 0; k < want.size(); ++k) {
                const float lift = brows_.perTarget[t][k].y;
                if (!want[k] || std::fabs(want[k]->y) < 0.05f || std::fabs(lift) < 0.05f) continue;
                (lift * want[k]->y < 0.f ? opposes : agrees) = true;
            }
            along[t] = !(opposes && !agrees);
        }
        std::vector<std::vector<double>> rows;
        std::vector<double> b;
        for (size_t k = 0; k < want.size(); ++k) {
            if (!want[k]) continue;
            for (int c = 0; c < 2; ++c) {
                // The height counts four times the width: it is what a brow says (a scan's
                // browDown draws the brows in as it lowers them, the FAPs lower them straight).
                const double weight = c == 1 ? 1.0 : 0.25;
                std::vector<double> row;
                for (size_t t = 0; t < brows_.targets.size(); ++t)
                    row.push_back(along[t] ? weight * double(brows_.perTarget[t][k][c]) : 0.0);
                rows.push_back(std::move(row));
                b.push_back(weight * double((*want[k])[c]));
            }
        }
        // A ridge of 0.01 mm^2 per unit weight: the solve follows the points, yet a target that
        // moves none of them stays at 0.
        const std::vector<double> w = boundedLeastSquares(rows, b, brows_.targets.size(), 0.01);
        for (size_t t = 0; t < brows_.targets.size(); ++t) out.morphWeights[brows_.targets[t]] = float(w[t]);
        if (brows_.replacesFaps)
            for (int n = 31; n <= 38; ++n) out[n] = 0.f;
    }
}

FapFrame BlendshapeDrive::retarget(const Face& face, const DeformRig& rig, const FapFrame& faps) const {
    FapFrame fapsAlone = faps;
    fapsAlone.morphWeights = {};
    // The lips as these FAPs put them on this face: only the measured points are deformed.
    std::vector<Vec3> positions(rig.vertexCount, Vec3{0.f});
    const gpu::FrameData data = makeFrameData(rig, fapsAlone);
    for (auto [g, i] : {std::pair{8, 1}, {8, 2}, {8, 3}, {8, 4}, {2, 1}, {2, 2}, {2, 3}, {9, 11}})
        if (face.hasFeaturePoint(fpId(g, i))) {
            const auto v = uint32_t(face.description.featurePointVertex[fpId(g, i).denseIndex()]);
            if (v < rig.vertexCount) deformPositions(rig, data, positions, v, v + 1);
        }
    const ArticulatoryState lips = measureArticulation(face, positions);
    // The jaw as the FAPs hold it: the shapes' jawOpen carries the lower lip no further than the
    // FAPs' jaw took the lower incisors (a sibilant's closest speaking space, JawTarget), the
    // lower lip's own shapes the rest.
    JawTarget jaw;
    if (hasLowerIncisor_) {
        const auto v = uint32_t(face.description.featurePointVertex[fpId(9, 11).denseIndex()]);
        if (v < rig.vertexCount) jaw = {1.f, std::max(0.f, rest_[kLowerIncisor].y - positions[v].y)};
    }
    FapFrame out = fapsAlone;
    for (int n = 3; n <= 22; ++n) out[n] = 0.f;
    for (int n = 51; n <= 60; ++n) out[n] = 0.f;
    applyLips(lips, out, jaw);
    applyBlink(0.5f * (faps[19] + faps[20]) / 1024.f, out);
    applyEyesAndBrows(rig, fapsAlone, out);
    return out;
}

std::vector<float> BlendshapeDrive::controlWeights(const FapFrame& frame) const {
    std::vector<float> out;
    for (const BlendshapeControl& c : controls_) out.push_back(frame.morphWeights[c.targets[0]]);
    return out;
}

namespace {

std::vector<size_t> movedTargets(const Face& face, std::span<const FapFrame> frames) {
    std::vector<size_t> out;
    for (size_t t = 0; t < face.morphTargets.size(); ++t)
        for (const FapFrame& f : frames)
            if (f.morphWeights[t] != 0.f) {
                out.push_back(t);
                break;
            }
    return out;
}

std::string jsonString(std::string_view s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        if (static_cast<unsigned char>(c) < 0x20) {
            char esc[8];
            std::snprintf(esc, sizeof esc, "\\u%04x", c);
            out += esc;
            continue;
        }
        out += c;
    }
    return out + "\"";
}

std::string csvField(std::string_view s) {
    if (s.find_first_of(",\"\n") == std::string_view::npos) return std::string(s);
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

}  // namespace

std::string morphWeightsJson(const Face& face, std::span<const FapFrame> frames, double fps) {
    const std::vector<size_t> moved = movedTargets(face, frames);
    char num[32];
    std::snprintf(num, sizeof num, "%.9g", fps);
    std::string out = "{\n  \"format\": \"labbra morph weights 1\",\n  \"face\": " + jsonString(face.name) +
                      ",\n  \"fps\": " + num + ",\n  \"targets\": [";
    for (size_t k = 0; k < moved.size(); ++k) out += (k ? ", " : "") + jsonString(face.morphTargets[moved[k]].name);
    out += "],\n  \"frames\": [";
    for (size_t i = 0; i < frames.size(); ++i) {
        out += i ? ",\n    [" : "\n    [";
        for (size_t k = 0; k < moved.size(); ++k) {
            std::snprintf(num, sizeof num, "%.5g", double(frames[i].morphWeights[moved[k]]));
            out += (k ? ", " : "") + std::string(num);
        }
        out += "]";
    }
    return out + "\n  ]\n}\n";
}

std::string morphWeightsCsv(const Face& face, std::span<const FapFrame> frames, double fps) {
    const std::vector<size_t> moved = movedTargets(face, frames);
    std::string out = "time_s,frame";
    for (size_t t : moved) out += "," + csvField(face.morphTargets[t].name);
    out += "\n";
    char num[32];
    for (size_t i = 0; i < frames.size(); ++i) {
        std::snprintf(num, sizeof num, "%.4f,%zu", double(i) / fps, i);
        out += num;
        for (size_t t : moved) {
            std::snprintf(num, sizeof num, ",%.5g", double(frames[i].morphWeights[t]));
            out += num;
        }
        out += "\n";
    }
    return out;
}

}  // namespace labbra
