#pragma once
//! \file The two cerebral hemispheres: the mid-sagittal plane of a brain image (reflective
//! symmetry) and the split of a whole-brain surface into a left and a right cortical surface,
//! each an open manifold whose boundary is the cut of the medial wall.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::hemisphere {

//! The plane { x : normal . x = offset } in world RAS mm, `normal` a unit vector pointing to
//! the subject's right (+x in RAS), so that the left hemisphere lies where
//! signed_distance() < 0.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double offset = 0;
  double signed_distance(const Eigen::Vector3d& x) const { return normal.dot(x) - offset; }
  //! The mirror image of x across the plane.
  Eigen::Vector3d reflect(const Eigen::Vector3d& x) const { return x - 2.0 * signed_distance(x) * normal; }
};

struct MidSagittalOptions {
  double grid_mm = 2.0;       //!< the image is averaged onto a grid of this spacing first
  int max_samples = 40000;    //!< brain voxels compared with their mirror images, at most
  double max_tilt_deg = 30;   //!< the search's bound on the normal's angle from the image's x axis
};

//! The plane of reflective symmetry of a brain (Ardekani et al. 1997's criterion, searched
//! directly): the plane whose mirror image of the brain best matches the brain, by the
//! normalised cross-correlation of the intensities at brain voxels with those at their mirror
//! points. `image` is zero outside the brain (the front end's masked, bias-corrected image).
struct MidSagittalPlane {
  Plane plane;
  double correlation = 0;  //!< the best normalised cross-correlation, -1..1
  double tilt_deg = 0;     //!< angle between the normal and the world x axis
  int samples = 0;         //!< brain voxels compared
};

//! Coarse scan of the tilt (yaw about S, roll about A) in 6-degree steps, each with its best
//! offset, then a coordinate descent on (yaw, roll, offset) down to 0.05 degree and 0.05 mm.
//! Deterministic (one thread, fixed sample order). Throws InvalidInputError when the image has
//! fewer than 100 brain voxels.
MidSagittalPlane find_midsagittal_plane(const volume::Volume& image, const MidSagittalOptions& options = {});

//! One hemisphere's surface cut out of a whole-brain mesh.
struct HemisphereSurface {
  mesh::TriangleMesh mesh;
  std::vector<int> source_vertex;  //!< per vertex of `mesh`: its index in the whole mesh
};

struct HemisphereSplit {
  HemisphereSurface left, right;
  int reassigned_components = 0;  //!< pieces the plane put on the wrong side, given back
  int cut_faces = 0;              //!< faces of kept vertices that the cut removed
  int dropped_vertices = 0;       //!< vertices of the whole mesh in neither hemisphere
};

//! Splits `mesh` (a closed manifold, the whole brain) into its two hemispheres.
//!
//! 1. Each vertex goes to the side of `plane` it lies on, unless `keep` (when not empty, one
//!    entry per vertex) drops it (the cerebellum, the brainstem, the medial wall).
//! 2. A real fissure is not a plane: where the medial surface of one hemisphere bulges across
//!    it, the bulge is a piece of that side not connected to the side's largest piece. Each such
//!    piece goes to the side whose largest piece it shares the most edges with (or is dropped
//!    when it touches neither).
//! 3. Each side keeps the faces whose three vertices it holds; vertices where the faces left do
//!    not form one fan (where the cut passes through a vertex) keep their largest fan only, and
//!    the largest face-connected component is the hemisphere. Vertex order is preserved.
//! The result is deterministic. `adjacency`: mesh::build_adjacency(mesh) when built before
//! (else it is built here).
HemisphereSplit split_hemispheres(const mesh::TriangleMesh& mesh, const Plane& plane,
                                  const std::vector<char>& keep = {},
                                  const mesh::VertexAdjacency* adjacency = nullptr);

//! Per vertex of the split mesh (`vertex_count` vertices): 0 in the left hemisphere, 1 in the
//! right one, -1 in neither.
std::vector<int> vertex_sides(const HemisphereSplit& split, int vertex_count);

//! Steps 2 and 3 of split_hemispheres() from a side per vertex (0 left, 1 right, -1 dropped):
//! for example a pial surface whose vertices take the hemisphere of their nearest white vertex.
HemisphereSplit split_by_side(const mesh::TriangleMesh& mesh, std::vector<int> side,
                              const mesh::VertexAdjacency* adjacency = nullptr);

//! The vertices of a whole-brain surface that are cerebral cortex, from the atlas labels
//! transferred onto it: a vertex is cortex unless it lies in a connected region of at least
//! `min_region_mm2` (by vertex area) of non-cortical vertices. Non-cortical are the vertices
//! whose label's name says cerebellum, vermis, brainstem or a deep nucleus
//! (is_non_cortical_name), and, when the
//! label set covers most of the surface (a parcellation, where the unlabelled vertices are the
//! medial wall, the cerebellum and the brainstem), the unlabelled ones. Smaller regions are
//! kept (they are holes in the labels, not in the cortex).
struct CortexMask {
  std::vector<char> keep;           //!< per vertex: 1 cortex, 0 dropped
  double labelled_area_share = 0;   //!< area share of the vertices with a label (not 0)
  bool unlabelled_dropped = false;  //!< whether unlabelled vertices counted as non-cortical
  double dropped_area_mm2 = 0;
};
CortexMask cortex_mask(const mesh::TriangleMesh& mesh, const std::vector<int>& labels,
                       const std::vector<double>& vertex_area, const std::vector<std::string>& label_names,
                       const std::vector<int>& label_indices, double min_region_mm2 = 300.0,
                       const mesh::VertexAdjacency* adjacency = nullptr);

//! True for a label name of the cerebellum, the vermis, the brainstem or a deep grey nucleus
//! (AAL's Cerebelum_*, Vermis_*, Thalamus_*, Caudate_*, Putamen_*, Pallidum_*, Amygdala_*;
//! FreeSurfer's Cerebellum-*, Brain-Stem, *-Thalamus, *-Accumbens-area), case-insensitively. The
//! hippocampus is kept (its name is part of ParaHippocampal's, which is cortex).
bool is_non_cortical_name(const std::string& name);

}  // namespace brainmatch::hemisphere
