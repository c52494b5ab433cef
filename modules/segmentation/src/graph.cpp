#include "brainmatch/segmentation/graph.h"

#include <boost/graph/graphml.hpp>
#include <boost/property_map/dynamic_property_map.hpp>
#include <boost/property_map/function_property_map.hpp>
#include <nlohmann/json.hpp>
#include <sstream>

#include "brainmatch/core/error.h"

namespace brainmatch::segmentation {

SulcusGraph make_graph(const LevelSegmentation& level) {
  SulcusGraph g(level.nodes.size());
  for (std::size_t i = 0; i < level.nodes.size(); ++i)
    g[static_cast<SulcusGraph::vertex_descriptor>(i)] = level.nodes[i];
  for (const auto& e : level.edges) {
    boost::add_edge(static_cast<SulcusGraph::vertex_descriptor>(e.a - 1),
                    static_cast<SulcusGraph::vertex_descriptor>(e.b - 1), e, g);
  }
  return g;
}

std::string to_graphml(const SulcusGraph& graph) {
  SulcusGraph& g = const_cast<SulcusGraph&>(graph);  // property maps need a mutable graph
  using V = SulcusGraph::vertex_descriptor;
  using E = SulcusGraph::edge_descriptor;
  boost::dynamic_properties dp;
  dp.property("id", boost::get(&SulcusNode::id, g));
  dp.property("area_mm2", boost::get(&SulcusNode::area_mm2, g));
  dp.property("vertex_count", boost::get(&SulcusNode::vertex_count, g));
  dp.property("extent_mm", boost::get(&SulcusNode::extent_mm, g));
  dp.property("depth_mm", boost::get(&SulcusNode::depth_mm, g));
  dp.property("parent", boost::get(&SulcusNode::parent, g));
  const char* axes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    dp.property(std::string("centroid_") + axes[k],
                boost::make_function_property_map<V, double>([&g, k](V v) { return g[v].centroid[k]; }));
    dp.property(std::string("normal_") + axes[k],
                boost::make_function_property_map<V, double>([&g, k](V v) { return g[v].mean_normal[k]; }));
    dp.property(
        std::string("direction_") + axes[k],
        boost::make_function_property_map<V, double>([&g, k](V v) { return g[v].principal_direction[k]; }));
  }
  dp.property("steps", boost::get(&SulcusEdge::steps, g));
  dp.property("gap_mm", boost::get(&SulcusEdge::gap_mm, g));
  dp.property("contact_length_mm", boost::get(&SulcusEdge::contact_length_mm, g));
  dp.property("pass_depth_mm", boost::get(&SulcusEdge::pass_depth_mm, g));
  (void)sizeof(E);
  std::ostringstream out;
  out.precision(9);
  boost::write_graphml(out, g, dp, true);
  return out.str();
}

std::string to_json(const SulcusGraph& g, int level) {
  using nlohmann::json;
  auto vec = [](const Eigen::Vector3d& v) { return json::array({v[0], v[1], v[2]}); };
  json nodes = json::array(), edges = json::array();
  for (auto v : boost::make_iterator_range(boost::vertices(g))) {
    const SulcusNode& n = g[v];
    nodes.push_back({{"id", n.id},
                     {"centroid", vec(n.centroid)},
                     {"area_mm2", n.area_mm2},
                     {"vertex_count", n.vertex_count},
                     {"mean_normal", vec(n.mean_normal)},
                     {"principal_direction", vec(n.principal_direction)},
                     {"extent_mm", n.extent_mm},
                     {"depth_mm", n.depth_mm},
                     {"parent", n.parent}});
  }
  for (auto e : boost::make_iterator_range(boost::edges(g))) {
    const SulcusEdge& d = g[e];
    edges.push_back({{"source", d.a},
                     {"target", d.b},
                     {"steps", d.steps},
                     {"gap_mm", d.gap_mm},
                     {"contact_length_mm", d.contact_length_mm},
                     {"pass_depth_mm", d.pass_depth_mm}});
  }
  json j = {{"level", level}, {"nodes", nodes}, {"edges", edges}};
  return j.dump(1) + "\n";
}

SulcusGraphFile from_json(const std::string& text, const std::string& source) {
  using nlohmann::json;
  SulcusGraphFile out;
  try {
    const json g = json::parse(text);
    const auto vec = [](const json& v) {
      return Eigen::Vector3d(v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>());
    };
    out.level = g.at("level");
    for (const auto& n : g.at("nodes")) {
      SulcusNode node;
      node.id = n.at("id");
      node.centroid = vec(n.at("centroid"));
      node.area_mm2 = n.at("area_mm2");
      node.vertex_count = n.at("vertex_count");
      node.mean_normal = vec(n.at("mean_normal"));
      node.principal_direction = vec(n.at("principal_direction"));
      node.extent_mm = n.at("extent_mm");
      node.depth_mm = n.at("depth_mm");
      node.parent = n.at("parent");
      if (node.id != static_cast<int>(out.nodes.size()) + 1)
        throw InvalidInputError(source + ": sulcus ids are not 1..N in order");
      out.nodes.push_back(node);
    }
    for (const auto& e : g.at("edges")) {
      SulcusEdge edge;
      edge.a = e.at("source");
      edge.b = e.at("target");
      edge.steps = e.at("steps");
      edge.gap_mm = e.at("gap_mm");
      edge.contact_length_mm = e.at("contact_length_mm");
      edge.pass_depth_mm = e.at("pass_depth_mm");
      const int n = static_cast<int>(out.nodes.size());
      if (edge.a < 1 || edge.a > n || edge.b < 1 || edge.b > n)
        throw InvalidInputError(source + ": edge " + std::to_string(edge.a) + "-" + std::to_string(edge.b) +
                                " names a sulcus that is not among the " + std::to_string(n) + " nodes");
      out.edges.push_back(edge);
    }
  } catch (const json::exception& e) {
    throw InvalidInputError(source + ": not a brainmatch sulcus graph (" + e.what() + ")");
  }
  return out;
}

}  // namespace brainmatch::segmentation
