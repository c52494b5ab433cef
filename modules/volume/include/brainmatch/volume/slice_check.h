#pragma once
//! \file The paper's Fig. 4 check: isosurface cross-sections drawn over image slices.
#include <array>
#include <cstdint>
#include <functional>

#include "brainmatch/core/png.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! Three orthogonal slices through the centre of the brain (axial, coronal, sagittal, side
//! by side, in radiological-free "neurological" display: patient right on the right of the
//! axial and coronal views, anterior up in the axial view, superior up otherwise) of the
//! grey image, with the cross-section of the isosurface `iso` in red. The slice planes are
//! the voxel planes closest to the world axial/coronal/sagittal planes. Each voxel is drawn
//! as `zoom` x `zoom` pixels and the red contour follows the bilinearly interpolated image.
RgbImage render_isovalue_check(const Volume& volume, double iso, int zoom = 3);

//! The same three slices of `image` with the contour where `field` (on the image's grid)
//! crosses `level` in red, through the centre of the voxels of `field` above it: the brain
//! mask's outline over the head (field = the mask, level 0.5).
RgbImage render_contour_check(const Volume& image, const Volume& field, double level, int zoom = 3);

//! The same three slices, through the centre of the labelled voxels, of `image` with the
//! label map `labels` (on the image's grid) drawn over it in `colour_of(label)` at
//! `opacity` (nearest voxel; label 0 shows the image alone): transfer's qc picture.
RgbImage render_label_slices(const Volume& image, const Volume& labels,
                             const std::function<std::array<std::uint8_t, 3>(int)>& colour_of, int zoom = 2,
                             double opacity = 0.6);

}  // namespace brainmatch::volume
