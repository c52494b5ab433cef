#pragma once
// Binary morphology on voxel grids for the brain mask: exact Euclidean distances in mm
// (anisotropic spacing), erosion and dilation by a ball, connected components, hole filling.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace brainmatch::brainmask::detail {

using Bits = std::vector<std::uint8_t>;

struct Grid {
  std::array<int, 3> size{0, 0, 0};
  Eigen::Vector3d spacing = Eigen::Vector3d::Ones();
  std::size_t count() const { return static_cast<std::size_t>(size[0]) * size[1] * size[2]; }
};

//! Squared distance (mm^2) from each voxel centre to the nearest voxel whose bit equals
//! `target` (Felzenszwalb-Huttenlocher, separable; +inf where there is none). Distances above
//! `cap` may come out as +inf (each pass drops them: faster, and exact up to `cap`).
std::vector<float> squared_distance(const Bits& bits, const Grid& grid, std::uint8_t target, int threads,
                                    float cap = std::numeric_limits<float>::infinity());

//! The voxel-index box of the set voxels, corners inclusive (empty: hi < lo).
struct Box {
  std::array<int, 3> lo{0, 0, 0}, hi{-1, -1, -1};
  bool empty() const { return hi[0] < lo[0]; }
};
Box bounding_box(const Bits& bits, const Grid& grid);

//! Voxels of `bits` farther than r mm from every voxel outside it.
Bits erode(const Bits& bits, const Grid& grid, double r_mm, int threads);
//! Voxels within r mm of a voxel of `bits`.
Bits dilate(const Bits& bits, const Grid& grid, double r_mm, int threads);
//! Closing: dilate then erode by r mm.
Bits close(const Bits& bits, const Grid& grid, double r_mm, int threads);
//! Opening: erode then dilate by r mm.
Bits open(const Bits& bits, const Grid& grid, double r_mm, int threads);

//! 6-connected components of the set voxels: label per voxel (0 = unset, 1.. in order of the
//! first voxel met in memory order) and the size of each label (index 0 unused).
std::vector<int> components(const Bits& bits, const Grid& grid, std::vector<long long>* sizes);

//! The largest 6-connected component (ties: the lowest label).
Bits largest_component(const Bits& bits, const Grid& grid);

//! Unset voxels not 6-connected to the grid's border through unset voxels become set.
Bits fill_holes(const Bits& bits, const Grid& grid);

//! Voxels of `allowed` reachable from `seed` through `allowed` in at most `steps`
//! 26-neighbour steps (a geodesic dilation).
Bits grow_within(const Bits& seed, const Bits& allowed, const Grid& grid, int steps);

}  // namespace brainmatch::brainmask::detail
