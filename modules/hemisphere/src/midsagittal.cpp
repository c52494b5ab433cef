// The mid-sagittal plane of a brain image by reflective symmetry: a coarse scan of the tilt,
// then a coordinate descent, on a 2 mm copy of the image.
#include <algorithm>
#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/hemisphere/hemisphere.h"
#include "brainmatch/volume/resample.h"

namespace brainmatch::hemisphere {

namespace {

using Eigen::Vector3d;

constexpr double kDegree = 3.14159265358979323846 / 180.0;

// The coarse image on an axis-aligned RAS grid, sampled trilinearly by world position (zero
// beyond the grid, as outside the brain).
class CoarseImage {
 public:
  CoarseImage(volume::Volume v) : v_(std::move(v)) {
    const Eigen::Matrix4d& m = v_.geometry.voxel_to_ras;
    origin_ = m.topRightCorner<3, 1>();
    inverse_step_ = Vector3d(1.0 / m(0, 0), 1.0 / m(1, 1), 1.0 / m(2, 2));
  }
  const volume::Volume& volume() const { return v_; }
  double sample(const Vector3d& x) const {
    const Vector3d u = (x - origin_).cwiseProduct(inverse_step_);
    const int i = static_cast<int>(std::floor(u.x())), j = static_cast<int>(std::floor(u.y())),
              k = static_cast<int>(std::floor(u.z()));
    const auto& s = v_.geometry.size;
    if (i < 0 || j < 0 || k < 0 || i + 1 >= s[0] || j + 1 >= s[1] || k + 1 >= s[2]) return 0.0;
    const double fx = u.x() - i, fy = u.y() - j, fz = u.z() - k;
    const std::size_t sx = 1, sy = static_cast<std::size_t>(s[0]), sz = sy * static_cast<std::size_t>(s[1]);
    const float* p = v_.voxels.data() + v_.index(i, j, k);
    const double c00 = p[0] + fx * (p[sx] - p[0]);
    const double c10 = p[sy] + fx * (p[sy + sx] - p[sy]);
    const double c01 = p[sz] + fx * (p[sz + sx] - p[sz]);
    const double c11 = p[sz + sy] + fx * (p[sz + sy + sx] - p[sz + sy]);
    const double c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
  }

 private:
  volume::Volume v_;
  Vector3d origin_, inverse_step_;
};

struct Sample {
  Vector3d x;
  double value;
};

struct Pose {
  double yaw = 0, roll = 0, shift = 0;  // degrees, degrees, mm along the normal from the centre
};

Vector3d pose_normal(const Pose& p) {
  const double y = p.yaw * kDegree, r = p.roll * kDegree;
  return {std::cos(r) * std::cos(y), std::cos(r) * std::sin(y), std::sin(r)};
}

Plane pose_plane(const Pose& p, const Vector3d& centre) {
  Plane plane;
  plane.normal = pose_normal(p);
  plane.offset = plane.normal.dot(centre) + p.shift;
  return plane;
}

// Normalised cross-correlation of the samples with their mirror images, over every
// `stride`-th sample.
double symmetry(const CoarseImage& image, const std::vector<Sample>& samples, const Plane& plane, std::size_t stride) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, n = 0;
  for (std::size_t i = 0; i < samples.size(); i += stride) {
    const double a = samples[i].value, b = image.sample(plane.reflect(samples[i].x));
    sa += a;
    sb += b;
    saa += a * a;
    sbb += b * b;
    sab += a * b;
    n += 1;
  }
  const double va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  if (va <= 0 || vb <= 0) return -1.0;
  return (sab - sa * sb / n) / std::sqrt(va * vb);
}

}  // namespace

MidSagittalPlane find_midsagittal_plane(const volume::Volume& image, const MidSagittalOptions& options) {
  // The brain's bounding box and centroid (world), then the coarse copy over the box.
  const auto& g = image.geometry;
  Eigen::AlignedBox3d box;
  Vector3d sum = Vector3d::Zero();
  double count = 0;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        if (image.at(i, j, k) > 0) {
          const Vector3d x = g.to_world(Vector3d(i, j, k));
          box.extend(x);
          sum += x;
          count += 1;
        }
  if (count < 100) throw InvalidInputError("mid-sagittal plane: the image has fewer than 100 brain voxels");
  const Vector3d centre = sum / count;
  const double step = options.grid_mm;
  volume::VolumeGeometry grid;
  const Vector3d lo = box.min() - Vector3d::Constant(2 * step);
  for (int a = 0; a < 3; ++a)
    grid.size[a] = static_cast<int>(std::ceil((box.max()[a] - lo[a] + 2 * step) / step)) + 1;
  grid.voxel_to_ras = Eigen::Matrix4d::Identity();
  grid.voxel_to_ras.topLeftCorner<3, 3>() *= step;
  grid.voxel_to_ras.topRightCorner<3, 1>() = lo;
  const CoarseImage coarse(volume::resample_mean(image, grid, 0.0));

  // Brain voxels of the coarse copy, every few of them up to max_samples, in grid order.
  std::vector<Sample> all;
  const auto& c = coarse.volume();
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i) {
        const float v = c.at(i, j, k);
        if (v > 0) all.push_back({grid.to_world(Vector3d(i, j, k)), v});
      }
  std::vector<Sample> samples;
  const std::size_t keep_every =
      std::max<std::size_t>(1, (all.size() + options.max_samples - 1) / std::max(1, options.max_samples));
  for (std::size_t i = 0; i < all.size(); i += keep_every) samples.push_back(all[i]);
  if (samples.size() < 50) throw InvalidInputError("mid-sagittal plane: the brain is too small to search");

  // Coarse scan: tilts every 6 degrees within the bound, each at its best of nine offsets,
  // on a quarter of the samples.
  const std::size_t coarse_stride = 4;
  auto score = [&](const Pose& p, std::size_t stride) { return symmetry(coarse, samples, pose_plane(p, centre), stride); };
  Pose best;
  double best_score = -2;
  const double bound = options.max_tilt_deg;
  for (double yaw = -bound; yaw <= bound + 1e-9; yaw += 6)
    for (double roll = -bound; roll <= bound + 1e-9; roll += 6) {
      if (std::hypot(yaw, roll) > bound + 1e-9) continue;
      for (double shift = -12; shift <= 12 + 1e-9; shift += 3) {
        const Pose p{yaw, roll, shift};
        const double s = score(p, coarse_stride);
        if (s > best_score) {
          best_score = s;
          best = p;
        }
      }
    }
  // Coordinate descent on all samples, halving the steps when no move helps.
  best_score = score(best, 1);
  double angle_step = 3, shift_step = 2;
  for (int round = 0; round < 1000 && (angle_step > 0.05 || shift_step > 0.05); ++round) {
    bool moved = false;
    for (int axis = 0; axis < 3; ++axis)
      for (int sign : {-1, 1}) {
        Pose p = best;
        if (axis == 0) p.yaw += sign * angle_step;
        if (axis == 1) p.roll += sign * angle_step;
        if (axis == 2) p.shift += sign * shift_step;
        if (std::hypot(p.yaw, p.roll) > bound + 1e-9) continue;
        const double s = score(p, 1);
        if (s > best_score + 1e-12) {
          best_score = s;
          best = p;
          moved = true;
        }
      }
    if (!moved) {
      angle_step *= 0.5;
      shift_step *= 0.5;
    }
  }
  MidSagittalPlane out;
  out.plane = pose_plane(best, centre);
  out.correlation = best_score;
  out.tilt_deg = std::acos(std::clamp(out.plane.normal.x(), -1.0, 1.0)) / kDegree;
  out.samples = static_cast<int>(samples.size());
  return out;
}

}  // namespace brainmatch::hemisphere
