#pragma once
//! \file The triangle mesh value type that flows between pipeline stages.
#include <Eigen/Core>
#include <array>
#include <vector>

namespace brainmatch::mesh {

//! An indexed triangle mesh in world millimetres (RAS+). Triangles are counter-clockwise
//! seen from outside, so face normals point outwards.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> faces;

  int vertex_count() const { return static_cast<int>(vertices.size()); }
  int face_count() const { return static_cast<int>(faces.size()); }
};

//! Topological summary of a mesh.
struct Topology {
  int vertices = 0;
  int edges = 0;
  int faces = 0;
  int components = 0;
  int boundary_edges = 0;         //!< edges with one incident face
  int non_manifold_edges = 0;     //!< edges with more than two incident faces
  int non_manifold_vertices = 0;  //!< vertices whose faces do not form one fan
  int inconsistent_edges = 0;     //!< interior edges whose two faces disagree on orientation
  int degenerate_faces = 0;       //!< faces with a repeated vertex index
  int euler_characteristic() const { return vertices - edges + faces; }
  //! True for a closed, oriented 2-manifold without degenerate faces.
  bool is_closed_manifold() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && non_manifold_vertices == 0 &&
           inconsistent_edges == 0 && degenerate_faces == 0;
  }
  //! Genus of a closed connected orientable surface: (2 - chi) / 2.
  int genus() const { return (2 * components - euler_characteristic()) / 2; }
};

//! Counts vertices, edges, components and every kind of manifold defect.
Topology analyze_topology(const TriangleMesh& mesh);

//! The edges of analyze_topology() and its boundary edges (those of one face), alone: no global
//! sort of the half-edges (transfer.json's counts of the four hemisphere surfaces of OASIS-02:
//! 0.22 -> 0.02 s of CPU, perf samples).
struct EdgeCounts {
  int edges = 0;
  int boundary_edges = 0;
};
EdgeCounts count_edges(const TriangleMesh& mesh);

//! Total surface area in mm².
double surface_area(const TriangleMesh& mesh);

//! Signed enclosed volume in mm³ (positive when faces are oriented outwards).
double enclosed_volume(const TriangleMesh& mesh);

//! Area-weighted face normals (not normalised; length = twice the triangle area).
Eigen::Vector3d face_normal(const TriangleMesh& mesh, int face);

//! Number of faces whose normal turned by more than `max_angle_rad` between two meshes with
//! the same faces (used to compare a mesh before and after a vertex move).
int count_flipped_faces(const TriangleMesh& before, const TriangleMesh& after, double max_angle_rad);

//! Result of keep_largest_component().
struct ComponentReport {
  int components = 0;  //!< connected components in the input
  int dropped_components = 0;
  int dropped_faces = 0;
  int dropped_vertices = 0;
};

//! Keeps the connected component (through shared vertices) with the most faces, the paper's
//! surface growing (section 4). Vertex order is preserved among the kept vertices.
//! Ties are broken by the lowest face index, so the result is deterministic.
TriangleMesh keep_largest_component(const TriangleMesh& mesh, ComponentReport* report = nullptr);

//! Labels of a finer mesh carried onto a coarser one: coarse vertex u takes the label most of
//! the fine vertices v with ancestor[v] == u carry (ties: the smaller label; none: 0).
//! Ancestors outside [0, coarse_vertices) are skipped.
std::vector<int> coarse_majority(const std::vector<int>& ancestor, const std::vector<int>& fine_labels,
                                 std::size_t coarse_vertices);

}  // namespace brainmatch::mesh
