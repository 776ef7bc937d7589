#pragma once
// Point columns (structure of arrays) and the frame change and subsampling applied to them.

#include <Eigen/Geometry>
#include <cstddef>
#include <vector>

namespace sc::sim {

// x[i], y[i], z[i] in metres; the frame is whatever the producer documents (e.g. p_sensor).
struct PointsSoA {
  std::vector<float> x, y, z;

  std::size_t size() const { return x.size(); }
  void clear() {
    x.clear();
    y.clear();
    z.clear();
  }
  void reserve(std::size_t n) {
    x.reserve(n);
    y.reserve(n);
    z.reserve(n);
  }
  void push_back(float px, float py, float pz) {
    x.push_back(px);
    y.push_back(py);
    z.push_back(pz);
  }
};

// p_b = T_b_a * p_a for every point, computed in double and rounded once to float.
PointsSoA transform_points(const Eigen::Isometry3d& T_b_a, const PointsSoA& p_a);

// The n indices floor(i * m / n), i = 0..n-1, of a regular stride through m items (increasing,
// distinct because n <= m). Throws std::invalid_argument when n > m.
std::vector<std::size_t> regular_stride_indices(std::size_t m, std::size_t n);

// Exactly n of the points, picked by regular_stride_indices(points.size(), n), order kept.
PointsSoA subsample_regular(const PointsSoA& points, std::size_t n);

// Picks items[indices[k]] for every k: applies the same subsample to a parallel column.
template <class T>
std::vector<T> gather(const std::vector<T>& items, const std::vector<std::size_t>& indices) {
  std::vector<T> out;
  out.reserve(indices.size());
  for (const std::size_t i : indices) {
    out.push_back(items[i]);
  }
  return out;
}

}  // namespace sc::sim
