#pragma once
//! \file Quality-control slices of a volume: the paper's Fig. 4 check (isosurface
//! cross-sections over image slices), a mask's outline, a label map over the image.
#include <functional>

#include "brainmatch/core/colour.h"
#include "brainmatch/core/png.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::render {

//! Three orthogonal slices through the centre of the brain (axial, coronal, sagittal, side
//! by side, in radiological-free "neurological" display: patient right on the right of the
//! axial and coronal views, anterior up in the axial view, superior up otherwise) of the
//! grey image, with the cross-section of the isosurface `iso` in red. The slice planes are
//! the voxel planes closest to the world axial/coronal/sagittal planes. Each voxel is drawn
//! as `zoom` x `zoom` pixels and the red contour follows the bilinearly interpolated image.
RgbImage render_isovalue_check(const volume::Volume& volume, double iso, int zoom = 3);

//! The same three slices of `image` with the contour where `field` (on the image's grid)
//! crosses `level` in red, through the centre of the voxels of `field` above it: the brain
//! mask's outline over the head (field = the mask, level 0.5).
RgbImage render_contour_check(const volume::Volume& image, const volume::Volume& field, double level,
                              int zoom = 3);

//! The same three slices, through the centre of the labelled voxels, of `image` with the
//! label map `labels` (on the image's grid) drawn over it in `colour_of(label)` at
//! `opacity` (nearest voxel; label 0 shows the image alone): transfer's qc picture.
RgbImage render_label_slices(const volume::Volume& image, const volume::Volume& labels,
                             const std::function<Rgb(int)>& colour_of, int zoom = 2, double opacity = 0.6);

//! `slices` (one of the pictures above, drawn from a volume on `geometry` at `zoom`) with a
//! band naming the views above them and orientation markers on them: L and R on the axial and
//! coronal views (patient right on the right), P and A on the sagittal view.
RgbImage with_slice_labels(const RgbImage& slices, const volume::VolumeGeometry& geometry, int zoom);

//! The label map over the image on `per_axis` slices per axis, evenly spread over the
//! labelled extent: one row per axis (axial, coronal, sagittal; orientation as above), each
//! slice named by its world position in mm and marked L/R (P/A). Voxels are drawn large
//! enough that a view is at least about 180 pixels. Transfer's labels-slices picture.
RgbImage render_label_mosaic(const volume::Volume& image, const volume::Volume& labels,
                             const std::function<Rgb(int)>& colour_of, int per_axis = 5, double opacity = 0.6);

}  // namespace brainmatch::render
