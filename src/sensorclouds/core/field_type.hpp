// Field value types: the closed set of element types a model field can have.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>
#include <type_traits>

namespace sc {

/// A 3-vector of float, stored packed (12 bytes) so a vec3 field is a plain array.
struct Vec3f {
  float x = 0.0f, y = 0.0f, z = 0.0f;
  friend constexpr Vec3f operator+(Vec3f a, Vec3f b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr Vec3f operator*(Vec3f a, float s) { return {a.x * s, a.y * s, a.z * s}; }
  friend constexpr bool operator==(Vec3f, Vec3f) = default;
};

enum class FieldType : std::uint8_t { f32, f64, i32, u8, u16, u32, vec3f };

template <class T>
inline constexpr bool is_field_value_v =
    std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::int32_t> ||
    std::is_same_v<T, std::uint8_t> || std::is_same_v<T, std::uint16_t> ||
    std::is_same_v<T, std::uint32_t> || std::is_same_v<T, Vec3f>;

/// What a type must be to live in a field.
template <class T>
concept FieldValue = is_field_value_v<T>;

/// `take_a ? a : b` by bit operations. In a loop over a column, GCC turns the conditional into a
/// conditional load and leaves the loop scalar; this select vectorises.
template <FieldValue T>
constexpr T select_value(bool take_a, T a, T b) {
  if constexpr (std::is_same_v<T, Vec3f>) {
    return {select_value(take_a, a.x, b.x), select_value(take_a, a.y, b.y),
            select_value(take_a, a.z, b.z)};
  } else {
    using U = std::conditional_t<
        sizeof(T) == 8, std::uint64_t,
        std::conditional_t<sizeof(T) == 4, std::uint32_t,
                           std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint8_t>>>;
    const auto m = static_cast<U>(U{0} - static_cast<U>(take_a));
    return std::bit_cast<T>(static_cast<U>((std::bit_cast<U>(a) & m) | (std::bit_cast<U>(b) & ~m)));
  }
}

template <FieldValue T>
constexpr FieldType field_type_of() {
  if constexpr (std::is_same_v<T, float>) return FieldType::f32;
  if constexpr (std::is_same_v<T, double>) return FieldType::f64;
  if constexpr (std::is_same_v<T, std::int32_t>) return FieldType::i32;
  if constexpr (std::is_same_v<T, std::uint8_t>) return FieldType::u8;
  if constexpr (std::is_same_v<T, std::uint16_t>) return FieldType::u16;
  if constexpr (std::is_same_v<T, std::uint32_t>) return FieldType::u32;
  if constexpr (std::is_same_v<T, Vec3f>) return FieldType::vec3f;
}

constexpr std::size_t size_of(FieldType t) {
  switch (t) {
    case FieldType::f32:
      return 4;
    case FieldType::f64:
      return 8;
    case FieldType::i32:
      return 4;
    case FieldType::u8:
      return 1;
    case FieldType::u16:
      return 2;
    case FieldType::u32:
      return 4;
    case FieldType::vec3f:
      return 12;
  }
  return 0;
}

constexpr std::string_view name_of(FieldType t) {
  switch (t) {
    case FieldType::f32:
      return "f32";
    case FieldType::f64:
      return "f64";
    case FieldType::i32:
      return "i32";
    case FieldType::u8:
      return "u8";
    case FieldType::u16:
      return "u16";
    case FieldType::u32:
      return "u32";
    case FieldType::vec3f:
      return "vec3f";
  }
  return "?";
}

/// Calls f(T{}) with the C++ type behind a runtime FieldType.
template <class F>
decltype(auto) visit_field_type(FieldType t, F&& f) {
  switch (t) {
    case FieldType::f32:
      return f(float{});
    case FieldType::f64:
      return f(double{});
    case FieldType::i32:
      return f(std::int32_t{});
    case FieldType::u8:
      return f(std::uint8_t{});
    case FieldType::u16:
      return f(std::uint16_t{});
    case FieldType::u32:
      return f(std::uint32_t{});
    case FieldType::vec3f:
      return f(Vec3f{});
  }
  return f(float{});
}

/// The value a voxel holds when nothing set it this cycle: NaN for floating types, 0 otherwise.
template <FieldValue T>
constexpr T no_value() {
  if constexpr (std::is_floating_point_v<T>) {
    return std::numeric_limits<T>::quiet_NaN();
  } else if constexpr (std::is_same_v<T, Vec3f>) {
    constexpr float nan = std::numeric_limits<float>::quiet_NaN();
    return Vec3f{nan, nan, nan};
  } else {
    return T{0};
  }
}

/// The one way to write a value of another type into a field (a kernel's write<>() takes only
/// the field's own type): defined for every input. Into an integer field, a floating value is
/// truncated toward zero and clamped to the field's range, NaN becomes 0; an integer or bool
/// is clamped. Into a floating field, a value beyond its range becomes an infinity of the same
/// sign; NaN stays NaN.
template <FieldValue T, class V>
  requires(std::is_arithmetic_v<T> && std::is_arithmetic_v<V>)
constexpr T field_cast(V v) {
  if constexpr (std::is_same_v<T, V>) {
    return v;
  } else if constexpr (std::is_floating_point_v<T>) {
    if constexpr (std::is_floating_point_v<V> && sizeof(V) > sizeof(T)) {
      constexpr V max = static_cast<V>(std::numeric_limits<T>::max());
      if (v > max) return std::numeric_limits<T>::infinity();
      if (v < -max) return -std::numeric_limits<T>::infinity();
    }
    return static_cast<T>(v);
  } else if constexpr (std::is_floating_point_v<V>) {
    if (!(v == v)) return T{0};  // NaN
    // The range's ends as V: exact for the field types' limits (powers of two less one are
    // rounded up, hence >=).
    constexpr V hi = static_cast<V>(std::numeric_limits<T>::max());
    constexpr V lo = static_cast<V>(std::numeric_limits<T>::min());
    if (v >= hi) return std::numeric_limits<T>::max();
    if (v <= lo) return std::numeric_limits<T>::min();
    return static_cast<T>(v);
  } else if constexpr (std::is_same_v<V, bool>) {
    return v ? T{1} : T{0};
  } else {
    using Wide = std::conditional_t<std::is_signed_v<V> || std::is_signed_v<T>, std::int64_t,
                                    std::uint64_t>;
    const auto w = static_cast<Wide>(v);
    if (std::is_signed_v<V> && !std::is_signed_v<T> && v < 0) return T{0};
    if (w > static_cast<Wide>(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
    if constexpr (std::is_signed_v<T>) {
      if (w < static_cast<Wide>(std::numeric_limits<T>::min()))
        return std::numeric_limits<T>::min();
    }
    return static_cast<T>(v);
  }
}

}  // namespace sc
