// The walking person: stays in the cell but for the door, walks in and out through it, stands
// about a metre from the arm, swings legs and arms, and its signed distance matches its capsules.

#include "sensorclouds/sim/person.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "sensorclouds/sim/arm.hpp"
#include "sensorclouds/sim/cell_layout.hpp"
#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

Aabb box_of(const Capsule& c) {
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(c.radius_m);
  return {c.a.cwiseMin(c.b) - r, c.a.cwiseMax(c.b) + r};
}

// Segment-to-segment distance by dense sampling of one segment against the exact point-segment
// distance to the other: within a few millimetres, and independent of the code under test.
double point_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + s * ab)).norm();
}
double capsule_gap(const Capsule& x, const Capsule& y) {
  double d = 1e9;
  for (int k = 0; k <= 200; ++k) {
    d = std::min(d, point_segment(x.a + (k / 200.0) * (x.b - x.a), y.a, y.b));
  }
  return d - x.radius_m - y.radius_m;
}

TEST(Person, StaysInsideTheCellExceptThroughTheDoor) {
  const WalkingPerson person;
  const CellLayout cell = make_cell_layout();
  const Door& door = cell.door;
  for (double t = 0.0; t < 30.0; t += 0.02) {
    for (const Capsule& c : person.capsules(t)) {
      const Aabb b = box_of(c);
      ASSERT_GT(b.lo.x(), -3.0) << t;
      ASSERT_LT(b.hi.x(), 3.0) << t;
      ASSERT_LT(b.hi.y(), 3.0) << t;
      ASSERT_GE(b.lo.z(), 0.0) << t;
      if (b.lo.y() <= door.wall_y_m) {  // at or beyond the wall y = -3: only inside the opening
        ASSERT_GT(b.lo.x(), door.x_min_m) << t;
        ASSERT_LT(b.hi.x(), door.x_max_m) << t;
        ASSERT_LT(b.hi.z(), door.height_m) << t;
      }
    }
  }
}

bool entirely_outside(const WalkingPerson& person, double t) {
  for (const Capsule& c : person.capsules(t)) {
    if (box_of(c).hi.y() >= -3.0) {
      return false;
    }
  }
  return true;
}
bool entirely_inside(const WalkingPerson& person, double t) {
  for (const Capsule& c : person.capsules(t)) {
    if (box_of(c).lo.y() <= -3.0) {
      return false;
    }
  }
  return true;
}

// Outside at the start and end of the period, inside while standing; the body's centre crosses
// the wall line exactly twice per period, both times within the door opening.
TEST(Person, EntersAndLeavesThroughTheDoor) {
  const WalkingPerson person;
  EXPECT_TRUE(entirely_outside(person, 0.0));
  EXPECT_TRUE(entirely_outside(person, 29.9));
  EXPECT_TRUE(entirely_inside(person, 0.5 * (person.arrive_s() + person.leave_s())));
  int crossings = 0;
  double previous_y = person.pose(0.0).xy.y();
  for (double t = 0.01; t < 30.0; t += 0.01) {
    const Eigen::Vector2d xy = person.pose(t).xy;
    if ((previous_y < -3.0) != (xy.y() < -3.0)) {
      ++crossings;
      EXPECT_GT(xy.x(), -2.25);
      EXPECT_LT(xy.x(), -1.35);
    }
    previous_y = xy.y();
  }
  EXPECT_EQ(crossings, 2);
}

TEST(Person, StandsStillForFiveSecondsAboutAMetreFromTheArm) {
  const WalkingPerson person;
  const Arm arm;
  EXPECT_NEAR(person.leave_s() - person.arrive_s(), 5.0, 1e-12);
  const Eigen::Vector2d spot = person.pose(person.arrive_s()).xy;
  double closest = 1e9;
  for (double t = person.arrive_s(); t <= person.leave_s(); t += 0.05) {
    EXPECT_LT((person.pose(t).xy - spot).norm(), 1e-12);
    EXPECT_EQ(person.pose(t).speed_mps, 0.0);
    for (const Capsule& p : person.capsules(t)) {
      for (const Capsule& a : arm.capsules(t)) {
        closest = std::min(closest, capsule_gap(p, a));
      }
    }
  }
  EXPECT_GT(closest, 0.75);
  EXPECT_LT(closest, 1.0);
  // Facing the arm (base at the origin) in the middle of the stand.
  const PersonPose mid = person.pose(person.arrive_s() + 2.5);
  const Eigen::Vector2d forward(std::cos(mid.heading_rad), std::sin(mid.heading_rad));
  EXPECT_GT(forward.dot(-mid.xy.normalized()), 0.999);
}

TEST(Person, NeverTouchesTheArmOrTheFurniture) {
  const WalkingPerson person;
  const Arm arm;
  const CellLayout cell = make_cell_layout();
  for (double t = 0.0; t < 30.0; t += 0.1) {
    for (const Capsule& p : person.capsules(t)) {
      for (const Capsule& a : arm.capsules(t)) {
        ASSERT_GT(capsule_gap(p, a), 0.3) << t;
      }
      for (const Shape& s : cell.shapes) {
        if (const Box* box = std::get_if<Box>(&s.geometry)) {
          for (int k = 0; k <= 20; ++k) {
            const Eigen::Vector3d q = box->T_world_box.inverse() * (p.a + (k / 20.0) * (p.b - p.a));
            const double d = (q.cwiseAbs() - box->half_extents_m).cwiseMax(0.0).norm();
            ASSERT_GT(d, p.radius_m) << t;
          }
        }
      }
    }
  }
}

// While walking the feet move apart along the heading, in opposition, and each hand swings
// against its own side's foot; while standing both legs hang straight. The lowest point of the
// body stays on (just above) the floor.
TEST(Person, WalksWithAGait) {
  const WalkingPerson person;
  const auto part = [](BodyPart p) { return static_cast<std::size_t>(p); };
  double max_spread = 0.0;
  int opposed = 0, samples = 0;
  const double t0 = person.spec().enter_at_s + 1.0;
  for (double t = t0; t < person.arrive_s() - 0.5; t += 0.05) {
    const PersonPose pose = person.pose(t);
    const Eigen::Vector3d forward(std::cos(pose.heading_rad), std::sin(pose.heading_rad), 0.0);
    const std::vector<Capsule> c = person.capsules(t);
    const double right_foot =
        (c[part(BodyPart::right_leg)].b - c[part(BodyPart::right_leg)].a).dot(forward);
    const double left_foot =
        (c[part(BodyPart::left_leg)].b - c[part(BodyPart::left_leg)].a).dot(forward);
    const double right_hand =
        (c[part(BodyPart::right_hand)].a - c[part(BodyPart::right_upper_arm)].a).dot(forward);
    max_spread = std::max(max_spread, std::abs(right_foot - left_foot));
    if (std::abs(right_foot) > 0.05) {
      ++samples;
      opposed += (right_foot * left_foot < 0.0 && right_foot * (right_hand - 0.0816) < 0.0);
    }
    double lowest = 1e9;
    for (const Capsule& k : c) {
      lowest = std::min(lowest, std::min(k.a.z(), k.b.z()) - k.radius_m);
    }
    EXPECT_GE(lowest, 0.0);
    EXPECT_LT(lowest, 0.01);
  }
  EXPECT_GT(max_spread, 0.4);  // a stride of about half a metre between the ankles
  EXPECT_GT(samples, 10);
  EXPECT_EQ(opposed, samples);
  const std::vector<Capsule> standing = person.capsules(person.arrive_s() + 2.0);
  for (const BodyPart leg : {BodyPart::right_leg, BodyPart::left_leg}) {
    const Capsule& c = standing[part(leg)];
    EXPECT_NEAR((c.b - c.a).normalized().z(), -1.0, 1e-12);
  }
}

TEST(Person, IsPeriodicAndDeterministic) {
  const WalkingPerson a;
  const WalkingPerson b;
  for (double t = 0.0; t < 30.0; t += 0.7) {
    const std::vector<Capsule> x = a.capsules(t);
    const std::vector<Capsule> y = b.capsules(t + 30.0);
    const std::vector<Capsule> z = a.capsules(t);
    ASSERT_EQ(x.size(), kBodyPartCount);
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_LT((x[i].a - y[i].a).norm(), 1e-9);
      EXPECT_LT((x[i].b - y[i].b).norm(), 1e-9);
      EXPECT_EQ(x[i].a, z[i].a);
      EXPECT_EQ(x[i].b, z[i].b);
    }
  }
}

// Continuous motion: no body point jumps between frames 10 ms apart (walking speed is
// 1.1 m/s; a hand may move a little faster than the body).
TEST(Person, MovesContinuously) {
  const WalkingPerson person;
  for (double t = 0.0; t < 30.0; t += 0.01) {
    const std::vector<Capsule> x = person.capsules(t);
    const std::vector<Capsule> y = person.capsules(t + 0.01);
    for (std::size_t i = 0; i < x.size(); ++i) {
      ASSERT_LT((x[i].a - y[i].a).norm(), 0.04) << t;
      ASSERT_LT((x[i].b - y[i].b).norm(), 0.04) << t;
    }
  }
}

TEST(Person, SignedDistanceMatchesTheCapsules) {
  const WalkingPerson person;
  std::mt19937_64 rng(7);
  for (const double t : {0.0, 4.0, 8.0, 12.5}) {
    const std::vector<Capsule> body = person.capsules(t);
    const Eigen::Vector2d xy = person.pose(t).xy;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d p(xy.x() + 1.2 * (uniform01(rng) - 0.5),
                              xy.y() + 1.2 * (uniform01(rng) - 0.5), 2.0 * uniform01(rng));
      double expected = 1e9;
      bool inside = false;
      for (const Capsule& c : body) {
        const double d = point_segment(p, c.a, c.b);
        expected = std::min(expected, d - c.radius_m);
        inside = inside || d <= c.radius_m;
      }
      const double got = person.signed_distance(p, t);
      EXPECT_NEAR(got, expected, 1e-12);
      EXPECT_EQ(got <= 0.0, inside);
    }
    // On the axis of a part: minus its radius or less; on its surface, facing out: zero.
    for (const Capsule& c : body) {
      EXPECT_LE(person.signed_distance(0.5 * (c.a + c.b), t), -c.radius_m + 1e-12);
    }
    const Capsule& head = body[static_cast<std::size_t>(BodyPart::head)];
    EXPECT_NEAR(person.signed_distance(head.a + Eigen::Vector3d(0, 0, head.radius_m), t), 0.0,
                1e-12);
  }
}

TEST(Person, SkinAndClothingTemperatureBands) {
  const WalkingPerson person;
  int skin = 0;
  for (std::size_t i = 0; i < kBodyPartCount; ++i) {
    const auto part = static_cast<BodyPart>(i);
    const float c = person.surfaces()[i].temperature_c;
    if (is_skin(part)) {
      ++skin;
      EXPECT_GE(c, 36.2f) << to_string(part);
      EXPECT_LE(c, 37.0f) << to_string(part);
    } else {
      EXPECT_GE(c, 28.0f) << to_string(part);
      EXPECT_LE(c, 33.0f) << to_string(part);
    }
  }
  EXPECT_EQ(skin, 6);  // forearms, hands, neck, head
  for (const Shape& s : person.shapes(5.0)) {
    EXPECT_EQ(s.label, Label::person);
  }
}

}  // namespace
}  // namespace sc::sim
