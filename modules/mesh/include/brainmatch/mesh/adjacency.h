#pragma once
//! \file Vertex neighbourhoods of an indexed mesh in compressed-row form.
#include <vector>

#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::mesh {

//! The 1-ring of every vertex: neighbours of v are indices[offsets[v] .. offsets[v+1]),
//! sorted increasingly (so traversals are deterministic).
struct VertexAdjacency {
  std::vector<int> offsets;
  std::vector<int> indices;
  int begin(int v) const { return offsets[v]; }
  int end(int v) const { return offsets[v + 1]; }
  int degree(int v) const { return offsets[v + 1] - offsets[v]; }
};

//! Builds the 1-rings from the faces (each undirected edge once per endpoint).
VertexAdjacency build_adjacency(const TriangleMesh& mesh);

}  // namespace brainmatch::mesh
