// The URDF chain (urdfdom + orocos-kdl) against the simulated arm's own Denavit-Hartenberg code,
// and against ROS-Industrial's UR5 description; and the errors a bad URDF gets.
#include "sensorclouds/robot/robot_model.hpp"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <random>

#include "sensorclouds/sim/arm.hpp"

namespace sc::robot {
namespace {

const std::filesystem::path kRosIndustrialUr5 =
    std::filesystem::path(SC_SHARED_DATA_DIR) / "robots/ur5/ur5.urdf";

double pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return std::max((a.translation() - b.translation()).norm(),
                  (a.linear() - b.linear()).cwiseAbs().maxCoeff());
}

sim::Arm dh_arm_at_origin() {
  sim::ArmSpec spec = sim::cell_arm_spec();
  spec.T_world_base = Eigen::Isometry3d::Identity();
  return sim::Arm(spec);
}

TEST(RobotModel, TheShippedUr5HasSixRevoluteJointsFromBaseToFlange) {
  const RobotModel m = embedded_ur5();
  EXPECT_EQ(m.name(), "ur5");
  ASSERT_EQ(m.joint_count(), 6u);
  EXPECT_EQ(m.joint_names()[0], "shoulder_pan_joint");
  EXPECT_EQ(m.joint_names()[5], "wrist_3_joint");
  ASSERT_EQ(m.link_count(), 8u);
  EXPECT_EQ(m.link_names().front(), "base");
  EXPECT_EQ(m.link_names().back(), "flange");
  EXPECT_DOUBLE_EQ(m.limits()[2].upper_rad, 3.141592653589793);
  EXPECT_DOUBLE_EQ(m.limits()[5].velocity_radps, 3.2);
  EXPECT_EQ(m.link_index("wrist_1_link"), 4u);
  EXPECT_FALSE(m.link_index("tool0").has_value());
}

TEST(RobotModel, ZeroAnglesPutTheFlangeWhereUrsParametersDo) {
  // At q = 0 the DH chain is a sum of translations: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
  const RobotModel m = embedded_ur5();
  const std::array<double, 6> q{};
  const Eigen::Vector3d p = m.link_pose(q, 7).translation();
  EXPECT_NEAR(p.x(), -0.425 - 0.39225, 1e-12);
  EXPECT_NEAR(p.y(), -(0.10915 + 0.0823), 1e-12);
  EXPECT_NEAR(p.z(), 0.089159 - 0.09465, 1e-12);
}

TEST(RobotModel, TheUrdfChainGivesTheDhCodesLinkPosesOverAThousandJointVectors) {
  const RobotModel m = embedded_ur5();
  const sim::Arm arm = dh_arm_at_origin();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::vector<Eigen::Isometry3d> T(m.link_count());
  double worst = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    sim::JointAngles q;
    for (double& a : q) a = angle(rng);
    m.link_poses(q, T);
    const auto dh = arm.dh_link_poses(q);
    // URDF link i+1 is DH frame i turned by q_{i+1} about its z; the flange is DH frame 6.
    for (std::size_t i = 0; i < 6; ++i) {
      const Eigen::Isometry3d unturned =
          T[i + 1] * Eigen::AngleAxisd(-q[i], Eigen::Vector3d::UnitZ());
      worst = std::max(worst, pose_error(unturned, dh[i]));
    }
    worst = std::max(worst, pose_error(T[7], dh[6]));
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(RobotModel, RosIndustrialsUr5BaseToTool0IsTheSameChain) {
  // An independent description of the same robot: ROS-Industrial's ur_description, whose `base`
  // is the controller's base frame and `tool0` the flange.
  ASSERT_TRUE(std::filesystem::exists(kRosIndustrialUr5)) << kRosIndustrialUr5;
  const RobotModel ros = RobotModel::from_urdf_file(kRosIndustrialUr5, "tool0");
  ASSERT_EQ(ros.joint_count(), 6u);
  const std::size_t tool0 = ros.link_count() - 1;
  ASSERT_EQ(ros.link_names()[tool0], "tool0");
  // `base` hangs off base_link on a fixed joint, beside the chain to tool0: its pose comes
  // from its own chain.
  const RobotModel ros_base = RobotModel::from_urdf_file(kRosIndustrialUr5, "base");
  ASSERT_EQ(ros_base.joint_count(), 0u);
  const Eigen::Isometry3d T_world_base = ros_base.link_pose({}, ros_base.link_count() - 1);

  const RobotModel ours = embedded_ur5();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  double worst = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    std::array<double, 6> q;
    for (double& a : q) a = angle(rng);
    const Eigen::Isometry3d theirs = T_world_base.inverse() * ros.link_pose(q, tool0);
    worst = std::max(worst, pose_error(theirs, ours.link_pose(q, 7)));
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(RobotModel, LinkPosesCheckTheirSizes) {
  const RobotModel m = embedded_ur5();
  std::array<double, 6> q{};
  std::array<Eigen::Isometry3d, 8> out;
  m.link_poses(q, out);
  std::array<double, 5> short_q{};
  EXPECT_THROW(m.link_poses(short_q, out), std::invalid_argument);
}

std::string error_of(const std::string& text, const std::string& tip = "") {
  try {
    (void)RobotModel::from_urdf_text(text, "cell.urdf", tip);
  } catch (const RobotModelError& e) {
    return e.what();
  }
  return "no error";
}

TEST(RobotModelErrors, EachNamesTheFileAndTheProblem) {
  EXPECT_EQ(error_of("not xml at all <"), "cell.urdf: not a valid URDF: Error document empty.");
  EXPECT_EQ(error_of("<robot name=\"r\"><link name=\"a\"></robot>"),
            "cell.urdf: not a valid URDF: Error reading end tag.");
  const std::string no_parent = R"(<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)";
  EXPECT_NE(error_of(no_parent).find("cell.urdf: not a valid URDF"), std::string::npos)
      << error_of(no_parent);
  const std::string fine = R"(<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <axis xyz="0 0 1"/></joint></robot>)";
  EXPECT_EQ(error_of(fine, "c"), "cell.urdf: no link named 'c'");
  const std::string floating = R"(<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="floating"><parent link="a"/><child link="b"/></joint></robot>)";
  EXPECT_EQ(error_of(floating),
            "cell.urdf: joint 'j' is floating or planar; a chain takes revolute, continuous, "
            "prismatic and fixed joints");
  EXPECT_THROW((void)RobotModel::from_urdf_file("/nonexistent/robot.urdf"), RobotModelError);
  try {
    (void)RobotModel::from_urdf_file("/nonexistent/robot.urdf");
  } catch (const RobotModelError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/robot.urdf: cannot open the file");
  }
}

TEST(RobotModel, AContinuousJointHasNoLimits) {
  const RobotModel m = RobotModel::from_urdf_text(
      R"(<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint></robot>)",
      "r.urdf");
  ASSERT_EQ(m.joint_count(), 1u);
  EXPECT_TRUE(std::isinf(m.limits()[0].upper_rad));
  // b sits 1 m along x and turns about its own z: its origin does not move with q.
  const std::array<double, 1> q{0.7};
  const Eigen::Isometry3d T = m.link_pose(q, 1);
  EXPECT_NEAR(T.translation().x(), 1.0, 1e-15);
  EXPECT_NEAR(Eigen::AngleAxisd(T.linear()).angle(), 0.7, 1e-12);
}

}  // namespace
}  // namespace sc::robot
