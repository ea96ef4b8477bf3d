// Checked JSON access for the parsers of outside data: every failure names the source, the
// line and the JSON path of the offending field. Exceptions stay inside this file's users.
#pragma once

#include <cmath>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>
#include "labbra/util/vec.h"

#include "labbra/util/result.h"

namespace labbra::json {

using Json = nlohmann::json;

// Thrown inside a parser, caught at its boundary and turned into an Error.
struct FieldError {
    std::string message;
};

inline Result<Json> parseText(std::string_view text, std::string_view source) {
    try {
        return Json::parse(text.begin(), text.end());
    } catch (const Json::out_of_range& e) {
        // e.g. a number too large for a double (found by the fuzzer: "77777777E7776").
        std::string what = e.what();
        const size_t pos = what.find("number overflow");
        return makeError(std::string(source) +
                         ": invalid JSON: " + (pos != std::string::npos ? what.substr(pos) : what));
    } catch (const Json::parse_error& e) {
        // Translate the byte offset into a line number.
        size_t line = 1;
        const size_t end = std::min<size_t>(e.byte, text.size());
        for (size_t i = 0; i < end; ++i)
            if (text[i] == '\n') ++line;
        std::string what = e.what();
        const size_t colon = what.find("parse error");
        if (colon != std::string::npos) what = what.substr(colon);
        return makeError(std::string(source) + ":" + std::to_string(line) + ": invalid JSON: " + what);
    } catch (const Json::exception& e) {
        return makeError(std::string(source) + ": invalid JSON: " + e.what());
    }
}

inline std::string join(std::string_view path, std::string_view key) {
    return path.empty() ? std::string(key) : std::string(path) + "." + std::string(key);
}
inline std::string join(std::string_view path, size_t index) {
    return std::string(path) + "[" + std::to_string(index) + "]";
}

inline const Json& member(const Json& object, std::string_view key, std::string_view path) {
    if (!object.is_object()) throw FieldError{std::string(path) + ": expected an object"};
    auto it = object.find(key);
    if (it == object.end()) throw FieldError{join(path, key) + ": missing"};
    return *it;
}

inline double number(const Json& v, std::string_view path) {
    if (!v.is_number()) throw FieldError{std::string(path) + ": expected a number"};
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw FieldError{std::string(path) + ": expected a finite number"};
    return d;
}

inline double numberIn(const Json& v, std::string_view path, double lo, double hi) {
    const double d = number(v, path);
    if (d < lo || d > hi)
        throw FieldError{std::string(path) + ": " + std::to_string(d) + " is outside [" + std::to_string(lo) + ", " +
                         std::to_string(hi) + "]"};
    return d;
}

inline int64_t integer(const Json& v, std::string_view path, int64_t lo, int64_t hi) {
    if (!v.is_number_integer() && !v.is_number_unsigned())
        throw FieldError{std::string(path) + ": expected an integer"};
    const int64_t i = v.is_number_unsigned() ? static_cast<int64_t>(std::min<uint64_t>(v.get<uint64_t>(), INT64_MAX))
                                             : v.get<int64_t>();
    if (i < lo || i > hi)
        throw FieldError{std::string(path) + ": " + std::to_string(i) + " is outside [" + std::to_string(lo) + ", " +
                         std::to_string(hi) + "]"};
    return i;
}

inline std::string string(const Json& v, std::string_view path) {
    if (!v.is_string()) throw FieldError{std::string(path) + ": expected a string"};
    return v.get<std::string>();
}

inline Vec3 vec3(const Json& v, std::string_view path, double lo = -1e4, double hi = 1e4) {
    if (!v.is_array() || v.size() != 3) throw FieldError{std::string(path) + ": expected an array of 3 numbers"};
    return {static_cast<float>(numberIn(v[0], join(path, 0), lo, hi)),
            static_cast<float>(numberIn(v[1], join(path, 1), lo, hi)),
            static_cast<float>(numberIn(v[2], join(path, 2), lo, hi))};
}

inline void onlyKeys(const Json& object, std::string_view path, std::initializer_list<std::string_view> allowed) {
    if (!object.is_object()) throw FieldError{std::string(path) + ": expected an object"};
    for (auto it = object.begin(); it != object.end(); ++it) {
        bool ok = false;
        for (auto a : allowed) ok = ok || it.key() == a;
        if (!ok) throw FieldError{join(path, it.key()) + ": unknown field"};
    }
}

}  // namespace labbra::json
