#pragma once
//! \file Padding for an isosurface that would be open: tissue reaching the field of view's edge.
#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! Whether any voxel on the grid's outer faces is at or above `iso` (the isosurface would be
//! open there).
bool touches_edge(const Volume& volume, double iso);

//! `volume` with one voxel of padding below `iso` on every side, the voxel-to-world map
//! shifted so that every voxel keeps its world position (the isosurface closes along the edge).
Volume padded_below(const Volume& volume, double iso);

}  // namespace brainmatch::volume
