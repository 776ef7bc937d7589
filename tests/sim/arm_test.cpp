// The arm: forward kinematics against hand-computed frames, the scripted motion's waypoints,
// smoothness and period, where the tool goes, and that the links never hit the furniture.

#include "sensorclouds/sim/arm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "sensorclouds/sim/cell.hpp"
#include "sensorclouds/sim/cell_layout.hpp"

namespace sc::sim {
namespace {

constexpr double kPi = std::numbers::pi;
// UR5 DH lengths, from Universal Robots' published table.
constexpr double d1 = 0.089159, a2 = 0.425, a3 = 0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823;

Arm arm_at_origin() {
  ArmSpec spec = cell_arm_spec();
  spec.T_world_base = Eigen::Isometry3d::Identity();
  return Arm(spec);
}

void expect_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol, const char* what) {
  EXPECT_LT((a - b).norm(), tol) << what << ": " << a.transpose() << " vs " << b.transpose();
}

// All zero: the arm lies stretched along base -x; the wrist offsets step along -y and down.
TEST(ArmKinematics, AllZeroMatchesHandComputedFrames) {
  const auto T = arm_at_origin().link_poses(JointAngles{0, 0, 0, 0, 0, 0});
  expect_near(T[0].translation(), {0, 0, 0}, 1e-12, "base");
  expect_near(T[1].translation(), {0, 0, d1}, 1e-12, "shoulder");
  expect_near(T[2].translation(), {-a2, 0, d1}, 1e-12, "elbow");
  expect_near(T[3].translation(), {-a2 - a3, 0, d1}, 1e-12, "wrist 1");
  expect_near(T[4].translation(), {-a2 - a3, -d4, d1}, 1e-12, "wrist 2");
  expect_near(T[5].translation(), {-a2 - a3, -d4, d1 - d5}, 1e-12, "wrist 3");
  expect_near(T[6].translation(), {-0.81725, -0.19145, -0.005491}, 1e-9, "flange");
  // Flange z axis along base -y.
  expect_near(T[6].linear().col(2), {0, -1, 0}, 1e-12, "flange z");
}

// Shoulder at -90 deg points the upper arm straight up; with wrist 1 at -90 deg the wrist
// offsets go up by d5 and along -y by d4 + d6 (worked by hand through the DH chain).
TEST(ArmKinematics, UprightPoseMatchesHandComputedFrames) {
  const auto T = arm_at_origin().link_poses(JointAngles{0, -kPi / 2, 0, -kPi / 2, 0, 0});
  expect_near(T[2].translation(), {0, 0, d1 + a2}, 1e-12, "elbow");
  expect_near(T[3].translation(), {0, 0, d1 + a2 + a3}, 1e-12, "wrist 1");
  expect_near(T[4].translation(), {0, -d4, d1 + a2 + a3}, 1e-12, "wrist 2");
  expect_near(T[5].translation(), {0, -d4, d1 + a2 + a3 + d5}, 1e-12, "wrist 3");
  expect_near(T[6].translation(), {0, -d4 - d6, d1 + a2 + a3 + d5}, 1e-12, "flange");
  for (const auto& pose : T) {
    EXPECT_NEAR(pose.linear().determinant(), 1.0, 1e-12);
  }
}

TEST(ArmKinematics, BaseJointTurnsTheWholeArmAboutVertical) {
  const Arm arm = arm_at_origin();
  const Eigen::Vector3d flange0 = arm.link_poses(JointAngles{0, 0, 0, 0, 0, 0})[6].translation();
  const Eigen::Vector3d flange90 =
      arm.link_poses(JointAngles{kPi / 2, 0, 0, 0, 0, 0})[6].translation();
  expect_near(flange90, {-flange0.y(), flange0.x(), flange0.z()}, 1e-12, "rotated flange");
}

TEST(ArmKinematics, CapsulesJoinTheFrameOrigins) {
  const Arm arm;
  const double t = 3.7;
  const auto T = arm.link_poses(t);
  const std::vector<Capsule> c = arm.capsules(t);
  ASSERT_EQ(c.size(), Arm::kShapeCount);
  for (std::size_t i = 0; i < 6; ++i) {
    expect_near(c[i].a, T[i].translation(), 1e-12, "link start");
    expect_near(c[i].b, T[i + 1].translation(), 1e-12, "link end");
    // Motor of joint i+1: centred on frame i's origin, along its z axis.
    const Capsule& m = c[Arm::kLinkCount + i];
    expect_near(0.5 * (m.a + m.b), T[i].translation(), 1e-12, "motor centre");
    EXPECT_NEAR(std::abs((m.b - m.a).normalized().dot(T[i].linear().col(2))), 1.0, 1e-12);
  }
  expect_near(c[6].b, arm.T_world_tool(arm.joint_angles(t)).translation(), 1e-12, "tool tip");
  for (const Shape& s : arm.shapes(t)) {
    EXPECT_EQ(s.label, Label::robot);
  }
}

TEST(ArmMotion, PassesEveryWaypointAndRepeatsEveryPeriod) {
  const Arm arm;
  ASSERT_NEAR(arm.spec().period_s, 9.0, 1e-12);
  for (const ArmWaypoint& w : arm.spec().waypoints) {
    const JointAngles q = arm.joint_angles(w.t_s);
    for (std::size_t j = 0; j < 6; ++j) {
      EXPECT_NEAR(q[j], w.q[j], 1e-12) << "t = " << w.t_s << ", joint " << j;
    }
  }
  for (double t = 0.0; t < 9.0; t += 0.37) {
    const JointAngles a = arm.joint_angles(t);
    const JointAngles b = arm.joint_angles(t + 9.0);
    const JointAngles c = arm.joint_angles(t - 18.0);
    for (std::size_t j = 0; j < 6; ++j) {
      EXPECT_NEAR(a[j], b[j], 1e-9);
      EXPECT_NEAR(a[j], c[j], 1e-9);
    }
  }
}

// Smooth: joint speed bounded everywhere (no jumps, also across the period), zero at waypoints.
TEST(ArmMotion, IsSmoothAndStopsAtWaypoints) {
  const Arm arm;
  const double dt = 1e-4;
  double max_speed = 0.0;
  for (double t = -0.5; t < 9.5; t += 0.01) {
    const JointAngles a = arm.joint_angles(t);
    const JointAngles b = arm.joint_angles(t + dt);
    for (std::size_t j = 0; j < 6; ++j) {
      max_speed = std::max(max_speed, std::abs(b[j] - a[j]) / dt);
    }
  }
  EXPECT_LT(max_speed, 3.14);  // rad/s: a UR5 joint's speed limit
  EXPECT_GT(max_speed, 0.1);   // it does move
  for (const ArmWaypoint& w : arm.spec().waypoints) {
    const JointAngles a = arm.joint_angles(w.t_s - dt);
    const JointAngles b = arm.joint_angles(w.t_s + dt);
    for (std::size_t j = 0; j < 6; ++j) {
      EXPECT_LT(std::abs(b[j] - a[j]) / (2 * dt), 1e-3) << "t = " << w.t_s;
    }
  }
}

// The tool tip points down 5 cm above the table top while picking and 10 cm above the big
// carton while placing (the layout's boxes, read back from the layout).
TEST(ArmMotion, PicksAboveTheTableAndPlacesAboveThePallet) {
  const Arm arm;
  const CellLayout cell = make_cell_layout();
  const auto top_of = [&cell](Label label, std::size_t nth) {
    std::size_t seen = 0;
    for (const Shape& s : cell.shapes) {
      if (s.label == label && std::holds_alternative<Box>(s.geometry) && seen++ == nth) {
        return *bounds(s);
      }
    }
    return Aabb{};
  };
  const Aabb table_top = top_of(Label::table, 0);
  const Aabb carton = top_of(Label::other, 2);  // pedestal, pallet, then the big carton
  for (const double t : {1.0, 1.3, 1.6}) {
    const Eigen::Isometry3d T = arm.T_world_tool(arm.joint_angles(t));
    expect_near(T.translation(), {0.55, -0.20, 0.80}, 2e-3, "pick");
    EXPECT_GT(-T.linear().col(2).z(), 0.9999);
    EXPECT_NEAR(T.translation().z() - table_top.hi.z(), 0.05, 2e-3);
    EXPECT_GT(T.translation().x(), table_top.lo.x());
    EXPECT_LT(T.translation().y(), table_top.hi.y());
  }
  for (const double t : {6.0, 6.3, 6.6}) {
    const Eigen::Isometry3d T = arm.T_world_tool(arm.joint_angles(t));
    expect_near(T.translation(), {-0.05, 0.70, 0.55}, 2e-3, "place");
    EXPECT_GT(-T.linear().col(2).z(), 0.9999);
    EXPECT_NEAR(T.translation().z() - carton.hi.z(), 0.106, 2e-3);
    EXPECT_GT(T.translation().x(), carton.lo.x());
    EXPECT_LT(T.translation().x(), carton.hi.x());
  }
}

// Distance from p to an oriented box (0 inside), by clamping in the box frame.
double distance_to_box(const Box& box, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d p = box.T_world_box.inverse() * p_world;
  const Eigen::Vector3d q = p.cwiseAbs() - box.half_extents_m;
  return q.cwiseMax(0.0).norm();
}

// Every capsule but the base column and the base motor (which stand on the pedestal) keeps clear
// of every box of the cell and of the floor over a whole cycle, sampled along its axis.
TEST(ArmMotion, NeverTouchesTheFurnitureOrTheFloor) {
  const Arm arm;
  const CellLayout cell = make_cell_layout();
  double closest = 1e9;
  for (double t = 0.0; t < 9.0; t += 0.05) {
    const std::vector<Capsule> c = arm.capsules(t);
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (i == 0 || i == Arm::kLinkCount) {
        continue;
      }
      for (int k = 0; k <= 20; ++k) {
        const Eigen::Vector3d p = c[i].a + (k / 20.0) * (c[i].b - c[i].a);
        ASSERT_GT(p.z() - c[i].radius_m, 0.0);
        for (const Shape& s : cell.shapes) {
          if (const Box* box = std::get_if<Box>(&s.geometry)) {
            const double gap = distance_to_box(*box, p) - c[i].radius_m;
            closest = std::min(closest, gap);
            ASSERT_GT(gap, 0.0) << "t = " << t << ", capsule " << i;
          }
        }
      }
    }
  }
  EXPECT_LT(closest, 0.05);  // it does work close to the table and cartons
}

TEST(ArmSurfaces, LinksAreWarmAndMotorsWarmerThanSkin) {
  const Arm arm;
  for (std::size_t i = 0; i < Arm::kShapeCount; ++i) {
    const float c = arm.surfaces()[i].temperature_c;
    if (i < Arm::kLinkCount) {
      EXPECT_GE(c, 26.0f);
      EXPECT_LE(c, 30.0f);
    } else {
      EXPECT_GE(c, 40.0f);
      EXPECT_LE(c, 50.0f);
    }
    EXPECT_FALSE(c >= 36.1f && c <= 37.2f);
    for (const float channel : arm.surfaces()[i].rgb) {
      EXPECT_GE(channel, 0.0f);
      EXPECT_LE(channel, 1.0f);
    }
  }
}

TEST(Arm, RejectsABadSpec) {
  ArmSpec spec = cell_arm_spec();
  spec.waypoints.clear();
  EXPECT_THROW(Arm{spec}, std::invalid_argument);
  spec = cell_arm_spec();
  spec.waypoints[1].t_s = 0.0;
  EXPECT_THROW(Arm{spec}, std::invalid_argument);
  spec = cell_arm_spec();
  spec.period_s = 0.0;
  EXPECT_THROW(Arm{spec}, std::invalid_argument);
}

}  // namespace
}  // namespace sc::sim

namespace sc::sim {
namespace {

// The arm's frames come from the shipped URDF through orocos-kdl; the DH product they were
// written from must give the same frames (position and orientation) at any angles.
TEST(ArmKinematics, UrdfChainGivesTheDhFrames) {
  const Arm arm;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-3.1, 3.1);
  double worst = 0.0;
  for (int i = 0; i < 200; ++i) {
    JointAngles q;
    for (double& a : q) a = angle(rng);
    const auto urdf = arm.link_poses(q);
    const auto dh = arm.dh_link_poses(q);
    for (std::size_t k = 0; k < urdf.size(); ++k) {
      worst = std::max(worst, (urdf[k].matrix() - dh[k].matrix()).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-9);
}

// The cell's arm runs its programme through the controller: a protective stop sent at 1 s
// freezes it (after the reaction and stop times) where the free programme moves on, and the
// tool's speed is then 0.
TEST(CellArm, FollowsItsControllersCommands) {
  const RobotCell cell;
  const RobotCell free_cell;
  EXPECT_EQ(cell.joint_angles(0.7), free_cell.arm().joint_angles(0.7));
  cell.controller().send({robot::MotionCommand::protective_stop, 0.0, 1.0});
  const JointAngles at_2 = cell.joint_angles(2.0), at_3 = cell.joint_angles(3.0);
  EXPECT_EQ(at_2, at_3);
  EXPECT_NE(free_cell.joint_angles(2.0), free_cell.joint_angles(3.0));
  EXPECT_EQ(cell.tool_speed(2.5), 0.0);
  EXPECT_GT(free_cell.tool_speed(0.5), 0.05);
  // Before the command took effect the two agree.
  EXPECT_EQ(cell.joint_angles(1.05), free_cell.joint_angles(1.05));
}

}  // namespace
}  // namespace sc::sim
