#pragma once
//! \file The sulcus topology graph as a Boost Graph Library graph, and its file formats.
#include <boost/graph/adjacency_list.hpp>
#include <string>
#include <vector>

#include "brainmatch/segmentation/segmentation.h"

namespace brainmatch::segmentation {

//! One graph per level: vertex i is sulcus id i + 1, bundled properties carry the node and
//! edge attributes.
using SulcusGraph =
    boost::adjacency_list<boost::vecS, boost::vecS, boost::undirectedS, SulcusNode, SulcusEdge>;

//! Builds the BGL graph of a level.
SulcusGraph make_graph(const LevelSegmentation& level);

//! GraphML (boost::write_graphml) with every node and edge attribute; vectors are written
//! as their x, y, z components (centroid_x, ...). Deterministic.
std::string to_graphml(const SulcusGraph& graph);

//! The same content as JSON (schema in docs/graph-json.md):
//! {"level": K, "nodes": [{"id", "centroid": [x,y,z], "area_mm2", "vertex_count",
//!   "mean_normal", "principal_direction", "extent_mm", "depth_mm", "parent"}],
//!  "edges": [{"source", "target", "steps", "gap_mm", "contact_length_mm", "pass_depth_mm"}]}
std::string to_json(const SulcusGraph& graph, int level);

//! A level's sulcus graph as to_json() writes it: every node and edge field, in file order.
struct SulcusGraphFile {
  int level = 0;
  std::vector<SulcusNode> nodes;  //!< sulcus id i is nodes[i - 1]
  std::vector<SulcusEdge> edges;
};

//! Reads what to_json() writes, every field of it. `source` names the text in errors: a
//! missing or mistyped field is an InvalidInputError "SOURCE: not a brainmatch sulcus graph
//! (...)", sulcus ids other than 1..N in order one saying so.
SulcusGraphFile from_json(const std::string& text, const std::string& source);

}  // namespace brainmatch::segmentation
