#pragma once
//! \file Volumes with analytic answers for tests: implicit shapes sampled on oblique,
//! anisotropic voxel grids.
#include <Eigen/Core>
#include <functional>

#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::shapes {

//! An n x n grid of unit squares in the plane z = 0, two triangles each; vertex x + n y is at (x, y, 0).
mesh::TriangleMesh grid_mesh(int n);

//! A voxel grid of `size` voxels with edge lengths `spacing` (mm), rotated by `rotation`
//! (applied to the voxel axes) and centred on `centre` (world RAS mm).
volume::VolumeGeometry oblique_geometry(const std::array<int, 3>& size, const Eigen::Vector3d& spacing,
                                        const Eigen::Matrix3d& rotation, const Eigen::Vector3d& centre);

//! A rotation by `degrees` about the unit vector `axis`.
Eigen::Matrix3d rotation(double degrees, const Eigen::Vector3d& axis);

//! Samples `field(world position)` at every voxel centre.
volume::Volume sample(const volume::VolumeGeometry& geometry,
                      const std::function<double(const Eigen::Vector3d&)>& field);

//! Signed distance fields, positive inside (so iso 0 gives the shape's boundary).
double sphere_field(const Eigen::Vector3d& p, const Eigen::Vector3d& centre, double radius);
//! Torus around the axis `axis` through `centre`, ring radius R, tube radius r.
double torus_field(const Eigen::Vector3d& p, const Eigen::Vector3d& centre, const Eigen::Vector3d& axis,
                   double R, double r);

//! An icosahedron subdivided `levels` times (each face into four), projected onto the sphere
//! of `radius` around the origin; faces counter-clockwise seen from outside.
mesh::TriangleMesh icosphere(int levels, double radius);

}  // namespace brainmatch::shapes
