// The mid-sagittal plane of images symmetric about a known tilted plane.
#include <gtest/gtest.h>

#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/hemisphere/hemisphere.h"
#include "brainmatch/testing/shapes.h"

namespace brainmatch::hemisphere {
namespace {

using Eigen::Vector3d;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Two hemispheres mirror-symmetric about `plane`: an ellipsoid split by a 4 mm fissure above
// a bridge, with an intensity pattern that varies along the plane and away from it.
volume::Volume symmetric_brain(const Plane& plane, const Eigen::Matrix3d& grid_rotation) {
  const Vector3d n = plane.normal;
  const Vector3d u = n.cross(Vector3d::UnitZ()).normalized(), w = n.cross(u);
  const auto geometry = shapes::oblique_geometry({110, 110, 100}, Vector3d(1.5, 1.5, 1.7), grid_rotation,
                                                 plane.offset * n + Vector3d(0, 4, -3));
  return shapes::sample(geometry, [&](const Vector3d& x) {
    const Vector3d c = x - plane.offset * n;
    const double d = n.dot(c), a = u.dot(c), b = w.dot(c);
    if (std::pow(d / 60, 2) + std::pow(a / 70, 2) + std::pow(b / 50, 2) > 1) return 0.0;
    if (std::abs(d) < 2 && b > -10) return 0.0;
    return 80 + 25 * std::sin(a / 6) * std::cos(b / 8) + 15 * std::cos(std::abs(d) / 4) + 0.1 * a;
  });
}

Plane tilted(double yaw_deg, double roll_deg, double offset) {
  Plane p;
  p.normal = Vector3d(std::cos(roll_deg * kDeg) * std::cos(yaw_deg * kDeg),
                      std::cos(roll_deg * kDeg) * std::sin(yaw_deg * kDeg), std::sin(roll_deg * kDeg));
  p.offset = offset;
  return p;
}

void expect_plane_near(const Plane& found, const Plane& truth, double angle_deg, double mm) {
  EXPECT_LT(std::acos(std::min(1.0, found.normal.dot(truth.normal))) / kDeg, angle_deg);
  // The two planes' distance at points of the brain 60 mm from the centre.
  for (const Vector3d& dir : {Vector3d(0, 60, 0), Vector3d(0, -60, 0), Vector3d(0, 0, 50), Vector3d(0, 0, -50)}) {
    const Vector3d on_truth = truth.offset * truth.normal + dir - truth.normal * truth.normal.dot(dir);
    EXPECT_LT(std::abs(found.signed_distance(on_truth)), mm) << dir.transpose();
  }
}

TEST(MidSagittalPlane, FindsTheKnownPlaneOfASymmetricBrain) {
  const Plane truth = tilted(7, -4, 3);
  const auto image = symmetric_brain(truth, shapes::rotation(20, Vector3d(1, 2, 3).normalized()));
  const MidSagittalPlane found = find_midsagittal_plane(image);
  EXPECT_GT(found.correlation, 0.85);  // not 1: the 2 mm copy samples the pattern obliquely
  EXPECT_GT(found.plane.normal.x(), 0.9);  // pointing to the right
  expect_plane_near(found.plane, truth, 0.5, 0.5);
  EXPECT_NEAR(found.tilt_deg, std::acos(truth.normal.x()) / kDeg, 0.5);
}

TEST(MidSagittalPlane, FindsAnUntiltedPlaneOffTheImageCentre) {
  const Plane truth = tilted(0, 0, -9);
  const MidSagittalPlane found = find_midsagittal_plane(symmetric_brain(truth, Eigen::Matrix3d::Identity()));
  expect_plane_near(found.plane, truth, 0.5, 0.5);
}

TEST(MidSagittalPlane, SameAnswerTwice) {
  const auto image = symmetric_brain(tilted(-12, 5, 1), shapes::rotation(-30, Vector3d(0, 1, 1).normalized()));
  const MidSagittalPlane a = find_midsagittal_plane(image), b = find_midsagittal_plane(image);
  EXPECT_EQ(a.plane.normal, b.plane.normal);
  EXPECT_EQ(a.plane.offset, b.plane.offset);
  expect_plane_near(a.plane, tilted(-12, 5, 1), 0.5, 0.5);
}

TEST(MidSagittalPlane, RefusesAnEmptyImage) {
  volume::Volume empty;
  empty.geometry.size = {10, 10, 10};
  empty.voxels.assign(1000, 0.0f);
  EXPECT_THROW(find_midsagittal_plane(empty), InvalidInputError);
}

}  // namespace
}  // namespace brainmatch::hemisphere
