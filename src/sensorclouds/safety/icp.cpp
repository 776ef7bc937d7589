#include "sensorclouds/safety/icp.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <stdexcept>
#include <unordered_map>

namespace sc::safety {
namespace {

// nanoflann's dataset interface over a vector of points (which must outlive the tree).
struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>* points = nullptr;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*points)[i][static_cast<Eigen::Index>(d)];
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                        PointsAdaptor, 3, std::uint32_t>;
constexpr std::size_t kLeafSize = 16;

bool finite(const Eigen::Vector3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// The plane through a point's neighbours (their mean and the normal), or nullopt where they
// form a line (or a single point) rather than a patch.
struct Plane {
  Eigen::Vector3d point;
  Eigen::Vector3d normal;
};
std::optional<Plane> pca_plane(const std::vector<Eigen::Vector3f>& points,
                               std::span<const std::uint32_t> neighbours, double min_planarity) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const std::uint32_t i : neighbours) mean += points[i].cast<double>();
  mean /= static_cast<double>(neighbours.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const std::uint32_t i : neighbours) {
    const Eigen::Vector3d d = points[i].cast<double>() - mean;
    covariance += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  const Eigen::Vector3d& lambda = eigen.eigenvalues();  // ascending
  if (!(lambda(2) > 0.0) || lambda(1) < min_planarity * lambda(2)) return std::nullopt;
  return Plane{mean, eigen.eigenvectors().col(0)};
}

// The linearised point-to-plane system of one iteration, about the centroid c of the moved
// source: a pair (p, q, n) contributes the residual r = n . (p - q), which a rotation w about c
// and a translation t change by ((p - c) x n) . w + n . t.
struct NormalEquations {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  double spread_m2 = 0.0;  // sum of |p - c|^2: scales rotations to lengths for conditioning
  std::size_t pairs = 0;
};

NormalEquations build_equations(const IcpTarget& target, std::span<const Eigen::Vector3d> source,
                                const Eigen::Isometry3d& T, const Eigen::Vector3d& c,
                                double distance_m) {
  NormalEquations e;
  const auto limit_m2 = static_cast<float>(distance_m * distance_m);
  for (const Eigen::Vector3d& p_sensor : source) {
    const Eigen::Vector3d p = T * p_sensor;
    const std::optional<IcpTarget::Nearest> q = target.nearest(p.cast<float>());
    if (!q || q->distance_sq_m2 > limit_m2) continue;
    const Eigen::Vector3d n = target.normals()[q->index].cast<double>();
    const double r = n.dot(p - target.points()[q->index].cast<double>());
    Eigen::Matrix<double, 6, 1> J;
    J.head<3>() = (p - c).cross(n);
    J.tail<3>() = n;
    e.H.noalias() += J * J.transpose();
    e.g.noalias() += r * J;
    e.spread_m2 += (p - c).squaredNorm();
    ++e.pairs;
  }
  return e;
}

// The weakest direction of the system against its strongest, rotations scaled by the pairs'
// spread about the centroid (so a radian and a metre weigh alike at the cloud's size).
double conditioning(const NormalEquations& e) {
  if (e.pairs == 0 || !(e.spread_m2 > 0.0)) return 0.0;
  const double length_m = std::sqrt(e.spread_m2 / static_cast<double>(e.pairs));
  Eigen::Matrix<double, 6, 1> s;
  s << 1.0 / length_m, 1.0 / length_m, 1.0 / length_m, 1.0, 1.0, 1.0;
  const Eigen::Matrix<double, 6, 6> scaled = s.asDiagonal() * e.H * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen(scaled,
                                                                         Eigen::EigenvaluesOnly);
  const double largest = eigen.eigenvalues()(5);
  return largest > 0.0 ? eigen.eigenvalues()(0) / largest : 0.0;
}

// The increment as an exact pose: rotate by w about c, then translate by t.
Eigen::Isometry3d increment(const Eigen::Matrix<double, 6, 1>& x, const Eigen::Vector3d& c) {
  const Eigen::Vector3d w = x.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d R = angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = R;
  d.translation() = c + x.tail<3>() - R * c;
  return d;
}

// Rounding accumulates over the products: keep the rotation a rotation.
void orthonormalize(Eigen::Isometry3d& T) {
  T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
}

}  // namespace

// --- the target -------------------------------------------------------------------------------

struct IcpTarget::Index {
  std::vector<Eigen::Vector3f> points, normals;
  PointsAdaptor adaptor{&points};
  KdTree tree{3, adaptor,
              nanoflann::KDTreeSingleIndexAdaptorParams(
                  kLeafSize, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex)};
};

IcpTarget::IcpTarget(std::span<const Eigen::Vector3f> p_world, const IcpTargetParams& params)
    : index_(std::make_unique<Index>()) {
  std::vector<Eigen::Vector3f> all;
  all.reserve(p_world.size());
  for (const Eigen::Vector3f& p : p_world) {
    if (finite(p)) all.push_back(p);
  }
  const std::size_t k =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(params.neighbours, 3)), all.size());
  if (k >= 3) {
    const PointsAdaptor adaptor{&all};
    const KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
    std::vector<std::uint32_t> neighbours(k);
    std::vector<float> distances(k);
    for (const Eigen::Vector3f& p : all) {
      const std::size_t found = tree.knnSearch(p.data(), k, neighbours.data(), distances.data());
      if (found < 3) continue;
      const auto plane = pca_plane(all, std::span(neighbours).first(found), params.min_planarity);
      if (!plane) continue;
      // The point moved onto its neighbourhood's plane: a noisy surface's points scatter about
      // it, and the plane of many is nearer the surface than any one of them.
      const Eigen::Vector3d q = p.cast<double>();
      index_->points.push_back(
          (q - plane->normal * plane->normal.dot(q - plane->point)).cast<float>());
      index_->normals.push_back(plane->normal.cast<float>());
    }
  }
  index_->tree.buildIndex();
}

IcpTarget::~IcpTarget() = default;
IcpTarget::IcpTarget(IcpTarget&&) noexcept = default;
IcpTarget& IcpTarget::operator=(IcpTarget&&) noexcept = default;

std::span<const Eigen::Vector3f> IcpTarget::points() const {
  return index_->points;
}
std::span<const Eigen::Vector3f> IcpTarget::normals() const {
  return index_->normals;
}

std::optional<IcpTarget::Nearest> IcpTarget::nearest(const Eigen::Vector3f& p_world) const {
  if (index_->points.empty() || !finite(p_world)) return std::nullopt;
  Nearest n;
  nanoflann::KNNResultSet<float, std::uint32_t> result(1);
  result.init(&n.index, &n.distance_sq_m2);
  index_->tree.findNeighbors(result, p_world.data(), nanoflann::SearchParams());
  if (result.size() == 0) return std::nullopt;
  return n;
}

// --- alignment --------------------------------------------------------------------------------

IcpResult align(const IcpTarget& target, std::span<const Eigen::Vector3f> p_sensor,
                const Eigen::Isometry3d& initial_world_sensor, const IcpParams& params) {
  IcpResult result;
  result.pose = initial_world_sensor;
  result.fitness = std::numeric_limits<double>::infinity();
  std::vector<Eigen::Vector3d> source;
  source.reserve(p_sensor.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : p_sensor) {
    if (!finite(p)) continue;
    source.push_back(p.cast<double>());
    mean += source.back();
  }
  if (source.empty() || target.empty() || !initial_world_sensor.matrix().allFinite()) return result;
  mean /= static_cast<double>(source.size());

  Eigen::Isometry3d T = initial_world_sensor;
  const double final_m = params.max_correspondence_m;
  double distance_m = std::max(params.initial_correspondence_m, final_m);
  bool settled = false;
  double conditioned = 0.0;
  for (int it = 0; it < params.max_iterations; ++it) {
    const Eigen::Vector3d c = T * mean;
    const NormalEquations e = build_equations(target, source, T, c, distance_m);
    result.iterations = it + 1;
    if (e.pairs < 6) break;
    const Eigen::Matrix<double, 6, 1> x = e.H.ldlt().solve(-e.g);
    if (!x.allFinite()) break;
    T = increment(x, c) * T;
    orthonormalize(T);
    if (distance_m <= final_m) {
      conditioned = conditioning(e);
      if (x.tail<3>().norm() < params.translation_epsilon_m &&
          x.head<3>().norm() < params.rotation_epsilon_rad) {
        settled = true;
        break;
      }
    }
    distance_m = std::max(final_m, distance_m * params.correspondence_shrink);
  }
  result.pose = T;

  // The fitness as PCL scores it: nearest neighbours, point to point.
  double sum_m2 = 0.0;
  const auto limit_m2 = static_cast<float>(final_m * final_m);
  for (const Eigen::Vector3d& p : source) {
    const std::optional<IcpTarget::Nearest> q = target.nearest((T * p).cast<float>());
    if (!q || q->distance_sq_m2 > limit_m2) continue;
    sum_m2 += q->distance_sq_m2;
    ++result.inliers;
  }
  if (result.inliers > 0) result.fitness = sum_m2 / static_cast<double>(result.inliers);
  const bool enough = static_cast<double>(result.inliers) >=
                      params.min_inlier_fraction * static_cast<double>(source.size());
  result.converged = settled && enough && conditioned >= params.min_conditioning;
  result.accepted = result.converged && result.fitness <= params.max_fitness_m2;
  return result;
}

// --- helpers ----------------------------------------------------------------------------------

std::vector<Eigen::Vector3f> voxel_downsample(std::span<const Eigen::Vector3f> points,
                                              double voxel_m) {
  if (!(voxel_m > 0.0) || !std::isfinite(voxel_m))
    throw std::invalid_argument("voxel_downsample: the voxel size must be positive");
  using Key = std::array<std::int64_t, 3>;
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = static_cast<std::uint64_t>(k[0]) * 0x9E3779B97F4A7C15ull;
      h ^= static_cast<std::uint64_t>(k[1]) * 0xC2B2AE3D27D4EB4Full + (h >> 29);
      h ^= static_cast<std::uint64_t>(k[2]) * 0x165667B19E3779F9ull + (h >> 31);
      return static_cast<std::size_t>(h);
    }
  };
  std::unordered_map<Key, std::size_t, KeyHash> slot;  // voxel -> index into sums
  std::vector<Eigen::Vector3d> sums;
  std::vector<std::uint32_t> counts;
  const double inv = 1.0 / voxel_m;
  for (const Eigen::Vector3f& p : points) {
    if (!finite(p)) continue;
    const Key k{static_cast<std::int64_t>(std::floor(p.x() * inv)),
                static_cast<std::int64_t>(std::floor(p.y() * inv)),
                static_cast<std::int64_t>(std::floor(p.z() * inv))};
    const auto [it, fresh] = slot.try_emplace(k, sums.size());
    if (fresh) {
      sums.emplace_back(Eigen::Vector3d::Zero());
      counts.push_back(0);
    }
    sums[it->second] += p.cast<double>();
    ++counts[it->second];
  }
  std::vector<Eigen::Vector3f> out(sums.size());
  for (std::size_t i = 0; i < sums.size(); ++i) out[i] = (sums[i] / counts[i]).cast<float>();
  return out;
}

PoseError pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return {(a.translation() - b.translation()).norm(),
          Eigen::Quaterniond(a.linear()).angularDistance(Eigen::Quaterniond(b.linear()))};
}

}  // namespace sc::safety
