// Point-to-plane ICP for the static world's scan: a sensor whose mount is known only roughly is
// registered against the world built so far, and its frame is merged only when the
// registration holds (the thesis' CloudBuilder).
//
// The target is a set of world points, each with the plane through its nearest neighbours (PCA:
// their mean, and the eigenvector of the smallest eigenvalue of their covariance as the normal);
// the point is moved onto that plane, which lies nearer a noisy surface than any one of its
// points. A point whose neighbourhood is a line rather than a patch (a laser's single slice, a
// thin edge) has no plane to lie on and is left out. align() then minimises the sum of squared
// distances of the sensor's points, moved by the pose, to the planes of their nearest target
// points: each iteration solves the small-angle linearisation (a 6 x 6 system) and applies the
// increment as an exact rotation. Pairs farther apart than a correspondence distance are not
// matched; that distance shrinks from a coarse start to the final one over the iterations, so a
// start 10 cm and 5 degrees off still finds the surfaces it belongs to, and the end is not
// pulled by them.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace sc::safety {

struct IcpTargetParams {
  int neighbours = 30;         // points in each normal's PCA neighbourhood (itself included)
  double min_planarity = 0.1;  // middle / largest eigenvalue; below, the neighbourhood is a line
};

/// World points with normals, and a k-d tree over them. Immutable once built; queries may run
/// on several threads at once.
class IcpTarget {
 public:
  /// Non-finite points are skipped, and so are points with no plane (see IcpTargetParams).
  explicit IcpTarget(std::span<const Eigen::Vector3f> p_world, const IcpTargetParams& params = {});
  ~IcpTarget();
  IcpTarget(IcpTarget&&) noexcept;
  IcpTarget& operator=(IcpTarget&&) noexcept;

  /// The points kept, each moved onto its plane, and their planes' unit normals.
  std::span<const Eigen::Vector3f> points() const;
  std::span<const Eigen::Vector3f> normals() const;
  std::size_t size() const { return points().size(); }
  bool empty() const { return size() == 0; }

  struct Nearest {
    std::uint32_t index = 0;  // into points() and normals()
    float distance_sq_m2 = 0.0f;
  };
  /// The nearest kept point, or nullopt for an empty target.
  std::optional<Nearest> nearest(const Eigen::Vector3f& p_world) const;

 private:
  struct Index;
  std::unique_ptr<Index> index_;
};

struct IcpParams {
  int max_iterations = 60;
  double max_correspondence_m = 0.05;     // the final distance: farther pairs are not matched
  double initial_correspondence_m = 0.5;  // the first iteration's; 0 or less: the final one
  double correspondence_shrink = 0.8;     // per iteration, down to the final distance
  double translation_epsilon_m = 1e-4;    // converged: an iteration at the final distance
  double rotation_epsilon_rad = 1e-4;     //   moves the pose less than both
  /// Accepted: converged and fitness at most this (about 3 cm RMS; the simulated cell's RGB-D
  /// camera, 2 to 3 cm of noise at 4 m, scores 4e-4 to 7e-4 in place).
  double max_fitness_m2 = 1e-3;
  /// Converged needs this fraction of the finite source points within max_correspondence_m at
  /// the end: the fitness counts only those, and a cloud slid half off the world onto a plane
  /// of it scores as well as one in place.
  double min_inlier_fraction = 0.6;
  /// The normal equations' weakest direction (rotations scaled by the points' spread) against
  /// their strongest: below this, the target does not pin the pose down in some direction (a
  /// floor alone, a laser's slice) and the result is not converged.
  double min_conditioning = 1e-3;
};

struct IcpResult {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // T_world_sensor found
  /// The increments fell below the epsilons at the final correspondence distance within
  /// max_iterations, with enough inliers and a well-conditioned system.
  bool converged = false;
  /// PCL's getFitnessScore at the final distance: the mean squared distance from each moved
  /// source point to its nearest target point, over the pairs within max_correspondence_m;
  /// infinite when there are none.
  double fitness = 0.0;
  int iterations = 0;
  std::size_t inliers = 0;  // source points within max_correspondence_m of the target
  bool accepted = false;    // converged and fitness <= max_fitness_m2: merge the frame
};

/// Registers the sensor's points (non-finite ones are skipped) onto the target, starting from
/// `initial_world_sensor`. Pairs are each source point and its nearest target point, within the
/// iteration's correspondence distance, all weighted alike (as PCL's). An empty source or
/// target, or a non-finite start, is not converged (fitness infinite, pose the initial one);
/// nothing throws for bad points.
IcpResult align(const IcpTarget& target, std::span<const Eigen::Vector3f> p_sensor,
                const Eigen::Isometry3d& initial_world_sensor, const IcpParams& params = {});

/// One point per cubic voxel of `voxel_m`: the mean of the finite points in it, in the order the
/// voxels are first met (as PCL's VoxelGrid, with the noise averaged). A cloud thinned to an
/// even density for a target or before align(). Throws std::invalid_argument for a voxel <= 0.
std::vector<Eigen::Vector3f> voxel_downsample(std::span<const Eigen::Vector3f> points,
                                              double voxel_m);

/// How far apart two poses are: |t_a - t_b| and the angle of R_a^T R_b.
struct PoseError {
  double translation_m = 0.0;
  double rotation_rad = 0.0;
};
PoseError pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace sc::safety
