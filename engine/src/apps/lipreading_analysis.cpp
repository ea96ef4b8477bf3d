// The analysis half of lipreading.h: the scores of a confusion matrix against the Italian
// homophenous groups, the groups found by clustering the confusions, the heat map, the CSV and
// the JSON report.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>

#include <nlohmann/json.hpp>

#include "apps/lipreading_internal.h"
#include "labbra/util/files.h"
#include "media/image_draw.h"

namespace labbra {

namespace fs = std::filesystem;

namespace {

constexpr std::array<std::string_view, 21> kConsonants = {"p", "b",  "m",  "f", "v", "t", "d", "n", "k",  "g", "s",
                                                          "z", "ts", "dz", "l", "r", "L", "J", "S", "tS", "dZ"};

const std::vector<ConsonantGroup>& groups() {
    static const std::vector<ConsonantGroup> kGroups = {
        {"bilabial", "p", {"p", "b", "m"}},
        {"labiodental", "f", {"f", "v"}},
        {"dental-velar", "t", {"t", "d", "n", "k", "g"}},
        {"sibilant", "s", {"s", "z", "ts", "dz"}},
        {"lateral-trill", "l", {"l", "r"}},
        {"palatal", "L", {"L", "J"}},
        {"postalveolar", "S", {"S", "tS", "dZ"}},
    };
    return kGroups;
}

}  // namespace

std::span<const std::string_view> lipreadingConsonants() { return kConsonants; }
std::span<const ConsonantGroup> italianConsonantGroups() { return groups(); }

namespace lipreading {

int groupOf(std::string_view consonant) {
    for (size_t g = 0; g < groups().size(); ++g)
        for (std::string_view m : groups()[g].members)
            if (m == consonant) return int(g);
    return -1;
}

// ---- the classifier: linear discriminant analysis with a shrunk pooled covariance ----

Status ShrinkageLda::train(const std::vector<std::vector<float>>& samples, const std::vector<int>& classes,
                           int classCount, double shrinkage) {
    if (samples.empty() || samples.size() != classes.size()) return makeError("lda: no training samples");
    const size_t d = samples[0].size(), n = samples.size();
    mean_.assign(d, 0.0);
    scale_.assign(d, 1.0);
    for (const auto& s : samples)
        for (size_t j = 0; j < d; ++j) mean_[j] += s[j];
    for (double& m : mean_) m /= double(n);
    for (size_t j = 0; j < d; ++j) {
        double v = 0;
        for (const auto& s : samples) v += (s[j] - mean_[j]) * (s[j] - mean_[j]);
        v /= double(n);
        // A feature that does not vary in training carries no information: weight 0.
        scale_[j] = v > 1e-12 ? 1.0 / std::sqrt(v) : 0.0;
    }
    centroids_.assign(size_t(classCount), std::vector<double>(d, 0.0));
    std::vector<int> counts(size_t(classCount), 0);
    std::vector<std::vector<double>> z(n, std::vector<double>(d));
    for (size_t i = 0; i < n; ++i) {
        for (size_t j = 0; j < d; ++j) z[i][j] = (samples[i][j] - mean_[j]) * scale_[j];
        for (size_t j = 0; j < d; ++j) centroids_[size_t(classes[i])][j] += z[i][j];
        ++counts[size_t(classes[i])];
    }
    present_.assign(size_t(classCount), false);
    for (int k = 0; k < classCount; ++k) {
        if (counts[size_t(k)] == 0) continue;
        present_[size_t(k)] = true;
        for (double& c : centroids_[size_t(k)]) c /= counts[size_t(k)];
    }
    // Pooled within-class covariance, shrunk toward its diagonal (Ledoit-Wolf style, fixed weight):
    // with ~4 samples per class the full estimate is singular.
    std::vector<double> cov(d * d, 0.0);
    for (size_t i = 0; i < n; ++i) {
        const auto& c = centroids_[size_t(classes[i])];
        for (size_t a = 0; a < d; ++a)
            for (size_t b = 0; b < d; ++b) cov[a * d + b] += (z[i][a] - c[a]) * (z[i][b] - c[b]);
    }
    const double dof = std::max<double>(1.0, double(n) - double(std::count(present_.begin(), present_.end(), true)));
    for (double& c : cov) c /= dof;
    for (size_t a = 0; a < d; ++a)
        for (size_t b = 0; b < d; ++b) {
            if (a != b)
                cov[a * d + b] *= 1.0 - shrinkage;
            else
                cov[a * d + b] += 1e-6;
        }
    // Cholesky factor L (lower): distances are |L^-1 (x - m)|^2.
    chol_.assign(d * d, 0.0);
    for (size_t a = 0; a < d; ++a)
        for (size_t b = 0; b <= a; ++b) {
            double sum = cov[a * d + b];
            for (size_t k = 0; k < b; ++k) sum -= chol_[a * d + k] * chol_[b * d + k];
            if (a == b) {
                if (!(sum > 0)) return makeError("lda: the covariance is not positive definite");
                chol_[a * d + a] = std::sqrt(sum);
            } else {
                chol_[a * d + b] = sum / chol_[b * d + b];
            }
        }
    dims_ = d;
    return {};
}

int ShrinkageLda::predict(const std::vector<float>& sample) const {
    const size_t d = dims_;
    std::vector<double> diff(d), y(d);
    int best = -1;
    double bestDistance = 0;
    for (size_t k = 0; k < centroids_.size(); ++k) {
        if (!present_[k]) continue;
        for (size_t j = 0; j < d; ++j) diff[j] = (sample[j] - mean_[j]) * scale_[j] - centroids_[k][j];
        double distance = 0;
        for (size_t a = 0; a < d; ++a) {  // forward substitution
            double s = diff[a];
            for (size_t b = 0; b < a; ++b) s -= chol_[a * d + b] * y[b];
            y[a] = s / chol_[a * d + a];
            distance += y[a] * y[a];
        }
        if (best < 0 || distance < bestDistance) best = int(k), bestDistance = distance;
    }
    return best;
}

// ---- scores ----

namespace {

DetectionScore detection(const std::vector<std::vector<int>>& confusion, const std::vector<bool>& positive) {
    double tp = 0, tn = 0, p = 0, n = 0;
    for (size_t i = 0; i < confusion.size(); ++i)
        for (size_t j = 0; j < confusion.size(); ++j) {
            const double c = confusion[i][j];
            if (positive[i])
                p += c, tp += positive[j] ? c : 0;
            else
                n += c, tn += positive[j] ? 0 : c;
        }
    DetectionScore s;
    const double total = p + n;
    if (total <= 0) return s;
    s.accuracy = (tp + tn) / total;
    s.chance = std::max(p, n) / total;
    s.balancedAccuracy = p > 0 && n > 0 ? 0.5 * (tp / p + tn / n) : s.accuracy;
    return s;
}

// Average-linkage agglomerative clustering on the symmetric confusion rate.
std::vector<int> clusterConfusions(const std::vector<std::vector<int>>& confusion, double threshold) {
    const size_t n = confusion.size();
    std::vector<std::vector<double>> rate(n, std::vector<double>(n, 0.0));
    for (size_t i = 0; i < n; ++i) {
        const double row = std::accumulate(confusion[i].begin(), confusion[i].end(), 0.0);
        for (size_t j = 0; j < n; ++j) rate[i][j] = row > 0 ? confusion[i][j] / row : 0.0;
    }
    std::vector<int> label(n);
    std::iota(label.begin(), label.end(), 0);
    for (;;) {
        double best = -1;
        int a = -1, b = -1;
        for (int p = 0; p < int(n); ++p)
            for (int q = p + 1; q < int(n); ++q) {
                if (label[size_t(p)] != p || label[size_t(q)] != q) continue;  // cluster representatives only
                double sum = 0;
                int pairs = 0;
                for (size_t i = 0; i < n; ++i)
                    for (size_t j = 0; j < n; ++j)
                        if (label[i] == p && label[j] == q) sum += 0.5 * (rate[i][j] + rate[j][i]), ++pairs;
                const double linkage = pairs ? sum / pairs : 0.0;
                if (linkage > best) best = linkage, a = p, b = q;
            }
        if (a < 0 || best < threshold) break;
        for (int& l : label)
            if (l == b) l = a;
    }
    return label;
}

double adjustedRandIndex(const std::vector<int>& x, const std::vector<int>& y) {
    const size_t n = x.size();
    if (n < 2) return 1.0;
    auto choose2 = [](double k) { return k * (k - 1) / 2; };
    std::map<std::pair<int, int>, int> both;
    std::map<int, int> ax, ay;
    for (size_t i = 0; i < n; ++i) ++both[{x[i], y[i]}], ++ax[x[i]], ++ay[y[i]];
    double index = 0, sx = 0, sy = 0;
    for (const auto& [k, v] : both) index += choose2(v);
    for (const auto& [k, v] : ax) sx += choose2(v);
    for (const auto& [k, v] : ay) sy += choose2(v);
    const double expected = sx * sy / choose2(double(n)), maximum = 0.5 * (sx + sy);
    return maximum - expected == 0 ? 1.0 : (index - expected) / (maximum - expected);
}

}  // namespace

void scoreCondition(LipreadingCondition& c, const std::vector<std::string>& consonants, double clusterThreshold) {
    const size_t n = consonants.size();
    double correct = 0, total = 0;
    c.perConsonant.assign(n, 0.0);
    std::vector<int> group(n);
    for (size_t i = 0; i < n; ++i) group[i] = groupOf(consonants[i]);
    std::vector<int> groupSize(groups().size(), 0);
    for (int g : group)
        if (g >= 0) ++groupSize[size_t(g)];
    std::vector<double> inGroup(groups().size(), 0), ofGroup(groups().size(), 0);
    double errorsInside = 0, errorsChance = 0, groupCorrect = 0;
    c.errors = 0;
    for (size_t i = 0; i < n; ++i) {
        const double row = std::accumulate(c.confusion[i].begin(), c.confusion[i].end(), 0.0);
        c.perConsonant[i] = row > 0 ? c.confusion[i][i] / row : 0.0;
        correct += c.confusion[i][i];
        total += row;
        for (size_t j = 0; j < n; ++j) {
            const int count = c.confusion[i][j];
            const bool same = group[i] >= 0 && group[i] == group[j];
            if (group[i] >= 0) ofGroup[size_t(group[i])] += count, inGroup[size_t(group[i])] += same ? count : 0;
            groupCorrect += same ? count : 0;
            if (i == j) continue;
            c.errors += count;
            errorsInside += same ? count : 0;
            // A wrong answer drawn uniformly from the other n - 1 consonants stays in the group this often.
            if (group[i] >= 0 && n > 1) errorsChance += count * double(groupSize[size_t(group[i])] - 1) / double(n - 1);
        }
    }
    c.accuracy = total > 0 ? correct / total : 0.0;
    c.chance = n ? 1.0 / double(n) : 0.0;
    c.groupAccuracy = total > 0 ? groupCorrect / total : 0.0;
    c.groupChance = 0;
    c.groups.clear();
    for (size_t g = 0; g < groups().size(); ++g) {
        if (groupSize[g] == 0) continue;
        const double share = double(groupSize[g]) / double(n);
        c.groupChance += share * share;
        c.groups.push_back({std::string(groups()[g].name), ofGroup[g] > 0 ? inGroup[g] / ofGroup[g] : 0.0, share});
    }
    c.errorsWithinGroups = c.errors ? errorsInside / c.errors : 0.0;
    c.errorsWithinGroupsChance = c.errors ? errorsChance / c.errors : 0.0;
    std::vector<bool> bilabial(n), labiodental(n);
    for (size_t i = 0; i < n; ++i) bilabial[i] = group[i] == 0, labiodental[i] = group[i] == 1;
    c.bilabialVsRest = detection(c.confusion, bilabial);
    c.labiodentalVsRest = detection(c.confusion, labiodental);
    const std::vector<int> clusters = clusterConfusions(c.confusion, clusterThreshold);
    c.clusters.clear();
    for (size_t i = 0; i < n; ++i) {
        if (clusters[i] != int(i)) continue;
        std::vector<std::string> members;
        for (size_t j = 0; j < n; ++j)
            if (clusters[j] == int(i)) members.push_back(consonants[j]);
        c.clusters.push_back(members);
    }
    c.adjustedRandIndex = adjustedRandIndex(clusters, group);
}

}  // namespace lipreading

Result<LipreadingCondition> scoreConfusions(const std::vector<std::vector<int>>& confusion,
                                            const std::vector<std::string>& consonants, double clusterThreshold) {
    if (consonants.size() < 2) return makeError("confusion: at least two consonants are needed");
    for (const std::string& c : consonants)
        if (lipreading::groupOf(c) < 0)
            return makeError("confusion: '" + c + "' is not one of the 21 Italian consonants (Festival names)");
    if (confusion.size() != consonants.size())
        return makeError("confusion: " + std::to_string(confusion.size()) + " rows for " +
                         std::to_string(consonants.size()) + " consonants");
    for (size_t i = 0; i < confusion.size(); ++i) {
        if (confusion[i].size() != consonants.size())
            return makeError("confusion: row " + std::to_string(i + 1) + " (" + consonants[i] + ") has " +
                             std::to_string(confusion[i].size()) + " columns, not " +
                             std::to_string(consonants.size()));
        for (int v : confusion[i])
            if (v < 0)
                return makeError("confusion: row " + std::to_string(i + 1) + " (" + consonants[i] +
                                 ") has a negative count");
    }
    if (!(clusterThreshold > 0 && clusterThreshold <= 1))
        return makeError("confusion: the cluster threshold must be within (0, 1]");
    LipreadingCondition c;
    c.name = "confusions";
    c.confusion = confusion;
    lipreading::scoreCondition(c, consonants, clusterThreshold);
    return c;
}

// ---- the heat map ----

Image confusionHeatMap(const LipreadingCondition& c, std::span<const std::string> consonants) {
    const int n = int(consonants.size()), cell = 30, left = 92, top = 84, legend = 90;
    Image img;
    img.width = left + n * cell + legend;
    img.height = top + n * cell + 40;
    img.rgba.assign(size_t(img.width) * size_t(img.height) * 4, 255);
    const Rgb black{20, 20, 20}, grey{110, 110, 110}, orange{230, 120, 20};
    char title[200];
    std::snprintf(title, sizeof title, "%s: %.1f%% correct (chance %.1f%%), groups %.1f%% (chance %.1f%%)",
                  c.name.c_str(), 100 * c.accuracy, 100 * c.chance, 100 * c.groupAccuracy, 100 * c.groupChance);
    drawText(img, 8, 8, title, black, 1);
    drawText(img, left, 30, "answered ->", grey, 1);
    drawText(img, 8, top - 16, "presented", grey, 1);
    auto colour = [](double f) {
        // White to a dark blue, linear in the fraction answered.
        const Rgb lo{255, 255, 255}, hi{8, 48, 107};
        Rgb out{};
        for (size_t k = 0; k < 3; ++k)
            out[k] = static_cast<uint8_t>(std::lround(lo[k] + (hi[k] - lo[k]) * std::clamp(f, 0.0, 1.0)));
        return out;
    };
    for (int i = 0; i < n; ++i) {
        const std::string& label = consonants[size_t(i)];
        drawText(img, left + i * cell + (cell - textWidth(label, 1)) / 2, top - 30, label, black, 1);
        drawText(img, left - 12 - textWidth(label, 1), top + i * cell + 9, label, black, 1);
        const double row = std::accumulate(c.confusion[size_t(i)].begin(), c.confusion[size_t(i)].end(), 0.0);
        for (int j = 0; j < n; ++j) {
            const double f = row > 0 ? c.confusion[size_t(i)][size_t(j)] / row : 0.0;
            fillRect(img, left + j * cell, top + i * cell, left + (j + 1) * cell, top + (i + 1) * cell, colour(f));
            if (f > 0) {
                const std::string pct = std::to_string(int(std::lround(100 * f)));
                drawText(img, left + j * cell + (cell - textWidth(pct, 1)) / 2, top + i * cell + 10, pct,
                         f > 0.5 ? Rgb{255, 255, 255} : black, 1);
            }
        }
    }
    // Grid lines, then the reference groups outlined on the diagonal (consecutive members).
    for (int k = 0; k <= n; ++k) {
        fillRect(img, left, top + k * cell, left + n * cell + 1, top + k * cell + 1, {220, 220, 220});
        fillRect(img, left + k * cell, top, left + k * cell + 1, top + n * cell + 1, {220, 220, 220});
    }
    for (int i = 0; i < n;) {
        const int g = lipreading::groupOf(consonants[size_t(i)]);
        int j = i + 1;
        while (j < n && g >= 0 && lipreading::groupOf(consonants[size_t(j)]) == g) ++j;
        const int x0 = left + i * cell, y0 = top + i * cell, x1 = left + j * cell, y1 = top + j * cell;
        fillRect(img, x0, y0, x1 + 1, y0 + 2, orange), fillRect(img, x0, y1 - 1, x1 + 1, y1 + 1, orange);
        fillRect(img, x0, y0, x0 + 2, y1 + 1, orange), fillRect(img, x1 - 1, y0, x1 + 1, y1 + 1, orange);
        i = j;
    }
    // Legend: the colour scale, and the outline's meaning.
    const int lx = left + n * cell + 20;
    for (int y = 0; y < n * cell; ++y)
        fillRect(img, lx, top + y, lx + 16, top + y + 1, colour(1.0 - double(y) / double(n * cell - 1)));
    drawText(img, lx + 20, top, "100%", black, 1);
    drawText(img, lx + 20, top + n * cell - 10, "0%", black, 1);
    fillRect(img, left, top + n * cell + 18, left + 16, top + n * cell + 20, orange);
    drawText(img, left + 22, top + n * cell + 13,
             "Italian homophenous groups (italian.md 5e); rows: % of each presented consonant", black, 1);
    return img;
}

// ---- the files ----

namespace {

double rounded(double v) { return std::round(v * 1e4) / 1e4; }

nlohmann::ordered_json detectionJson(const DetectionScore& d) {
    return {{"accuracy", rounded(d.accuracy)},
            {"chance", rounded(d.chance)},
            {"balanced_accuracy", rounded(d.balancedAccuracy)}};
}

}  // namespace

namespace lipreading {

nlohmann::ordered_json conditionJson(const LipreadingCondition& c, const std::vector<std::string>& consonants) {
    nlohmann::ordered_json j;
    j["description"] = c.description;
    j["accuracy"] = rounded(c.accuracy);
    j["chance"] = rounded(c.chance);
    nlohmann::ordered_json groupsJson = nlohmann::ordered_json::object();
    for (const GroupScore& g : c.groups)
        groupsJson[g.name] = {{"accuracy", rounded(g.accuracy)}, {"chance", rounded(g.chance)}};
    j["group_accuracy"] = groupsJson;
    j["group_accuracy_overall"] = {{"accuracy", rounded(c.groupAccuracy)}, {"chance", rounded(c.groupChance)}};
    j["bilabial_vs_rest"] = detectionJson(c.bilabialVsRest);
    j["labiodental_vs_rest"] = detectionJson(c.labiodentalVsRest);
    j["errors"] = c.errors;
    j["errors_within_groups"] = {{"fraction", rounded(c.errorsWithinGroups)},
                                 {"chance", rounded(c.errorsWithinGroupsChance)}};
    nlohmann::ordered_json per = nlohmann::ordered_json::object();
    for (size_t i = 0; i < consonants.size(); ++i) per[consonants[i]] = rounded(c.perConsonant[i]);
    j["per_consonant"] = per;
    j["clusters"] = c.clusters;
    j["adjusted_rand_index"] = rounded(c.adjustedRandIndex);
    j["confusion"] = c.confusion;
    return j;
}

std::string confusionCsv(const LipreadingCondition& c, const std::vector<std::string>& consonants) {
    std::string out = "presented\\answered";
    for (const std::string& s : consonants) out += "," + s;
    out += "\n";
    for (size_t i = 0; i < consonants.size(); ++i) {
        out += consonants[i];
        for (int v : c.confusion[i]) out += "," + std::to_string(v);
        out += "\n";
    }
    return out;
}

}  // namespace lipreading

std::string lipreadingJson(const LipreadingReport& r) {
    nlohmann::ordered_json j;
    j["format"] = "labbra-lipreading-report";
    j["version"] = 1;
    if (!r.conditions.empty()) {
        const nlohmann::ordered_json headline = lipreading::conditionJson(r.conditions.front(), r.consonants);
        j["condition"] = r.conditions.front().name;
        for (const char* key :
             {"accuracy", "chance", "group_accuracy", "group_accuracy_overall", "bilabial_vs_rest",
              "labiodental_vs_rest", "errors_within_groups", "per_consonant", "clusters", "adjusted_rand_index"})
            j[key] = headline[key];
    }
    j["consonants"] = r.consonants;
    j["vowels"] = r.vowels;
    j["repetitions"] = r.repetitions;
    j["seed"] = r.seed;
    j["stimuli"] = r.stimuli;
    j["frames_rendered"] = r.framesRendered;
    j["device"] = r.deviceName;
    j["wall_s"] = std::round(r.wallS * 10) / 10;
    j["classifier"] = "shrinkage LDA on pixel features, one centroid per consonant and vowel, leave-one-repetition-out";
    nlohmann::ordered_json reference = nlohmann::ordered_json::array();
    for (const ConsonantGroup& g : groups()) {
        std::vector<std::string> members(g.members.begin(), g.members.end());
        reference.push_back({{"name", g.name}, {"prototype", g.prototype}, {"members", members}});
    }
    j["reference_groups"] = reference;
    nlohmann::ordered_json conditions = nlohmann::ordered_json::object();
    for (const LipreadingCondition& c : r.conditions) conditions[c.name] = lipreading::conditionJson(c, r.consonants);
    j["conditions"] = conditions;
    j["warnings"] = r.warnings;
    return j.dump(1) + "\n";
}

Result<std::vector<std::string>> writeLipreadingReport(const LipreadingReport& r, const LipreadingOutputs& o) {
    if (o.directory.empty()) return makeError("lipreading: the output directory is empty");
    std::error_code ec;
    fs::create_directories(o.directory, ec);
    if (ec) return makeError(o.directory + ": cannot create the directory (" + ec.message() + ")");
    std::vector<std::string> written;
    for (const LipreadingCondition& c : r.conditions) {
        const std::string csv = (fs::path(o.directory) / ("confusion_" + c.name + ".csv")).string();
        if (auto st = writeFileAtomically(csv, lipreading::confusionCsv(c, r.consonants)); !st) return st.error();
        written.push_back(csv);
        const std::string png = (fs::path(o.directory) / ("confusion_" + c.name + ".png")).string();
        if (auto st = writePng(confusionHeatMap(c, r.consonants), png); !st) return st.error();
        written.push_back(png);
    }
    if (r.keyFrames.width > 0) {
        const std::string png = (fs::path(o.directory) / "key_frames.png").string();
        if (auto st = writePng(r.keyFrames, png); !st) return st.error();
        written.push_back(png);
    }
    const std::string json = o.reportPath.empty() ? (fs::path(o.directory) / "report.json").string() : o.reportPath;
    if (auto st = writeFileAtomically(json, lipreadingJson(r)); !st) return st.error();
    written.push_back(json);
    return written;
}

std::string LipreadingReport::briefReport() const {
    char line[512];
    std::snprintf(line, sizeof line,
                  "%d stimuli (%zu consonants x %zu vowels x %d repetitions), %d frames read in %.1f s on %s\n",
                  stimuli, consonants.size(), vowels.size(), repetitions, framesRendered, wallS, deviceName.c_str());
    std::string out = line;
    std::snprintf(line, sizeof line, "%-14s %9s %9s %13s %13s %12s\n", "condition", "correct", "groups",
                  "p b m vs rest", "f v vs rest", "errors in grp");
    out += line;
    for (const auto& c : conditions) {
        std::snprintf(
            line, sizeof line,
            "%-14s %8.1f%% %8.1f%% %12.1f%% %12.1f%% %11.1f%%   (chance %.1f%%, %.1f%%, %.1f%%, %.1f%%, %.1f%%)\n",
            c.name.c_str(), 100 * c.accuracy, 100 * c.groupAccuracy, 100 * c.bilabialVsRest.accuracy,
            100 * c.labiodentalVsRest.accuracy, 100 * c.errorsWithinGroups, 100 * c.chance, 100 * c.groupChance,
            100 * c.bilabialVsRest.chance, 100 * c.labiodentalVsRest.chance, 100 * c.errorsWithinGroupsChance);
        out += line;
    }
    return out;
}

}  // namespace labbra
