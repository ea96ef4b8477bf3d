// `labbra faps`: the FAP table (fap_table.inc) seen through one face.
#include <cstdio>

#include <nlohmann/json.hpp>

#include "labbra/face/face.h"

namespace labbra {

std::string fapListing(const Face& face) {
    std::string out;
    char line[256];
    std::snprintf(line, sizeof line, "%-3s %-22s %-6s %-3s %-15s %-6s %-4s %s\n", "#", "name", "unit", "U/B",
                  "+direction", "FP", "QP", "implemented");
    out += line;
    for (const auto& f : fapTable()) {
        std::snprintf(line, sizeof line, "%-3d %-22s %-6s %-3s %-15s %-6s %-4d %s\n", f.number,
                      std::string(f.name).c_str(), std::string(toString(f.unit)).c_str(), f.bidirectional ? "B" : "U",
                      std::string(toString(f.direction)).c_str(),
                      f.featurePoint.valid() ? f.featurePoint.toString().c_str() : "-", f.quantiserStep,
                      face.implementsFap(f.number) ? "yes" : (f.number <= 2 ? "high-level" : "no"));
        out += line;
    }
    return out;
}

std::string fapListingJson(const Face& face) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& f : fapTable()) {
        nlohmann::json row;
        row["number"] = f.number;
        row["name"] = f.name;
        if (!f.alternativeName.empty()) row["alternative_name"] = f.alternativeName;
        row["group"] = f.group;
        row["unit"] = toString(f.unit);
        row["bidirectional"] = f.bidirectional;
        row["direction"] = toString(f.direction);
        row["feature_point"] =
            f.featurePoint.valid() ? nlohmann::json(f.featurePoint.toString()) : nlohmann::json(nullptr);
        row["quantiser_step"] = f.quantiserStep;
        row["description"] = f.description;
        row["implemented"] = face.implementsFap(f.number);
        out.push_back(std::move(row));
    }
    return out.dump(2) + "\n";
}

}  // namespace labbra
