// The vector types of the public API: millimetre positions, directions, normals and linear
// colours. They are plain values (tightly packed floats, no padding), so a span of them can be
// copied straight into a host's vertex buffer, and they carry only the arithmetic a caller needs
// to move points around. The engine does its own geometry with GLM inside the library, so no
// third-party header reaches a program that includes labbra.
#pragma once

#include <cmath>
#include <cstddef>

namespace labbra {

struct Vec3 {
    float x = 0.f, y = 0.f, z = 0.f;

    constexpr Vec3() = default;
    constexpr explicit Vec3(float all) : x(all), y(all), z(all) {}  // Vec3{10.f} is (10, 10, 10)
    constexpr Vec3(float xValue, float yValue, float zValue) : x(xValue), y(yValue), z(zValue) {}

    constexpr float& operator[](size_t i) { return i == 0 ? x : i == 1 ? y : z; }
    constexpr float operator[](size_t i) const { return i == 0 ? x : i == 1 ? y : z; }

    constexpr Vec3& operator+=(Vec3 o) {
        x += o.x;
        y += o.y;
        z += o.z;
        return *this;
    }
    constexpr Vec3& operator-=(Vec3 o) {
        x -= o.x;
        y -= o.y;
        z -= o.z;
        return *this;
    }
    constexpr Vec3& operator*=(float s) {
        x *= s;
        y *= s;
        z *= s;
        return *this;
    }
    friend constexpr Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
    friend constexpr Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
    friend constexpr Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
    friend constexpr Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
    friend constexpr Vec3 operator*(float s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
    friend constexpr Vec3 operator/(Vec3 a, float s) { return {a.x / s, a.y / s, a.z / s}; }
    // Component by component (a per-axis scale, as the semi-axes of a zone of influence are).
    friend constexpr Vec3 operator*(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
    friend constexpr Vec3 operator/(Vec3 a, Vec3 b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }
    friend constexpr bool operator==(Vec3 a, Vec3 b) = default;
};

struct Vec4 {
    float x = 0.f, y = 0.f, z = 0.f, w = 0.f;

    constexpr Vec4() = default;
    constexpr explicit Vec4(float all) : x(all), y(all), z(all), w(all) {}
    constexpr Vec4(float xValue, float yValue, float zValue, float wValue)
        : x(xValue), y(yValue), z(zValue), w(wValue) {}
    constexpr Vec4(Vec3 xyz, float wValue) : x(xyz.x), y(xyz.y), z(xyz.z), w(wValue) {}

    constexpr float& operator[](size_t i) { return i == 0 ? x : i == 1 ? y : i == 2 ? z : w; }
    constexpr float operator[](size_t i) const { return i == 0 ? x : i == 1 ? y : i == 2 ? z : w; }
    constexpr Vec3 xyz() const { return {x, y, z}; }
    friend constexpr Vec4 operator+(Vec4 a, Vec4 b) { return {a.x + b.x, a.y + b.y, a.z + b.z, a.w + b.w}; }
    friend constexpr Vec4 operator-(Vec4 a, Vec4 b) { return {a.x - b.x, a.y - b.y, a.z - b.z, a.w - b.w}; }
    friend constexpr Vec4 operator*(Vec4 a, float s) { return {a.x * s, a.y * s, a.z * s, a.w * s}; }
    friend constexpr Vec4 operator*(float s, Vec4 a) { return {s * a.x, s * a.y, s * a.z, s * a.w}; }
    friend constexpr bool operator==(Vec4 a, Vec4 b) = default;
};

constexpr float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline float length(Vec3 v) { return std::sqrt(dot(v, v)); }
inline Vec3 normalize(Vec3 v) { return v / length(v); }  // v must be non-zero

// Tightly packed: a std::vector<Vec3> is 3 floats a vertex, as the GPU buffers and glTF are.
static_assert(sizeof(Vec3) == 3 * sizeof(float) && alignof(Vec3) == alignof(float));
static_assert(sizeof(Vec4) == 4 * sizeof(float) && alignof(Vec4) == alignof(float));

}  // namespace labbra
