#pragma once
//! \file Marching cubes isosurface extraction (paper, section 4).
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::isosurface {

//! Extracts the isosurface `value == iso` of a volume.
//!
//! A voxel is inside when its value is strictly above `iso` (the bright tissue). Vertices lie
//! on cell edges by linear interpolation (the interpolation parameter is kept 1e-3 away from
//! the cell corners so no two vertices coincide), are shared between cells (one vertex per
//! crossed edge) and are returned in world RAS millimetres. Ambiguous cell faces are always
//! resolved the same way, separating the inside corners, so neighbouring cells agree and a
//! closed object gives a closed, consistently oriented 2-manifold. Triangles are
//! counter-clockwise seen from outside (normals point from bright to dark), whatever the
//! handedness of the voxel-to-world map. Loops whose fan would join two vertices of one cell
//! face get a vertex at their centre. The volume is cut into fixed slabs of cells processed
//! by `threads` threads (0: one per core) and stitched in slab order, so the output is the
//! same for any thread count.
mesh::TriangleMesh marching_cubes(const volume::Volume& volume, double iso, int threads = 0);

}  // namespace brainmatch::isosurface
