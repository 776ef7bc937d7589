// Mean of the values inserted into a voxel this cycle (f32, f64, vec3f).
#pragma once

#include <cstdint>
#include <string_view>
#include <type_traits>

#include "sensorclouds/core/field_type.hpp"

namespace sc {

struct Mean {
  static constexpr std::string_view name = "mean";
  template <class T>
  static constexpr bool accepts = std::is_floating_point_v<T> || std::is_same_v<T, Vec3f>;
  template <class T>
  using Output = T;
  template <class T>
  struct State {
    T sum{};
  };
  struct Shared {
    std::uint32_t count = 0;  // one count for all the fields of a registration (x, y, z)
  };

  void share(Shared& s, float /*weight*/) const { ++s.count; }
  template <class T>
  void accumulate(State<T>& s, const T& v, float /*weight*/) const {
    s.sum = s.sum + v;
  }
  // Without a branch: the quotient is computed for an empty voxel too and discarded by a
  // select on the bits (select_value), so the loop over the active set vectorises.
  template <class T>
  void finalize(const State<T>& s, const Shared& shared, T& out) const {
    const bool any = shared.count != 0;
    if constexpr (std::is_same_v<T, Vec3f>) {
      const float c = static_cast<float>(shared.count);
      out = select_value(any, Vec3f{s.sum.x / c, s.sum.y / c, s.sum.z / c}, out);
    } else {
      // A division, as PCL's VoxelGrid does.
      out = select_value(any, s.sum / static_cast<T>(shared.count), out);
    }
  }
};

/// Mean weighted by the trust of the device each value came from (its Device::weight).
struct TrustMean {
  static constexpr std::string_view name = "trust_mean";
  template <class T>
  static constexpr bool accepts = std::is_floating_point_v<T> || std::is_same_v<T, Vec3f>;
  template <class T>
  using Output = T;
  template <class T>
  struct State {
    T weighted_sum{};
  };
  struct Shared {
    double weight_sum = 0.0;  // double: f64 fields keep their precision
  };

  void share(Shared& s, float weight) const { s.weight_sum += static_cast<double>(weight); }
  template <class T>
  void accumulate(State<T>& s, const T& v, float weight) const {
    if constexpr (std::is_same_v<T, Vec3f>) {
      s.weighted_sum = s.weighted_sum + v * weight;
    } else {
      s.weighted_sum += v * static_cast<T>(weight);
    }
  }
  template <class T>
  void finalize(const State<T>& s, const Shared& shared, T& out) const {
    if (!(shared.weight_sum > 0.0)) return;
    if constexpr (std::is_same_v<T, Vec3f>) {
      const auto w = static_cast<float>(shared.weight_sum);
      out = {s.weighted_sum.x / w, s.weighted_sum.y / w, s.weighted_sum.z / w};
    } else {
      out = s.weighted_sum / static_cast<T>(shared.weight_sum);
    }
  }
};

}  // namespace sc
