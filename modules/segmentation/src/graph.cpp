#include "brainmatch/segmentation/graph.h"

#include <boost/graph/graphml.hpp>
#include <boost/property_map/dynamic_property_map.hpp>
#include <boost/property_map/function_property_map.hpp>
#include <nlohmann/json.hpp>
#include <algorithm>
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
  const auto refuse = [&source](const std::string& what) {
    throw InvalidInputError(source + ": not a brainmatch sulcus graph (" + what + ")");
  };
  try {
    const json g = json::parse(text);
    // Integers must be JSON integers in range: nlohmann converts 1e300 or 2^63 to int with
    // undefined behaviour or wrap-around.
    const auto integer = [&](const json& o, const char* key, long long lo, long long hi) {
      const json& v = o.at(key);
      if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi ||
          (v.is_number_unsigned() && v.get<unsigned long long>() > static_cast<unsigned long long>(hi)))
        refuse(std::string("`") + key + "` is " + v.dump() + ", not an integer in [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "]");
      return static_cast<int>(v.get<long long>());
    };
    const auto number = [&](const json& o, const char* key) {
      const json& v = o.at(key);
      if (!v.is_number()) refuse(std::string("`") + key + "` is " + v.dump() + ", not a number");
      return v.get<double>();
    };
    const auto vec = [&](const json& o, const char* key) {
      const json& v = o.at(key);
      if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
        refuse(std::string("`") + key + "` is not three numbers");
      return Eigen::Vector3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
    };
    constexpr long long kMaxId = 1 << 30;
    out.level = integer(g, "level", 0, 63);
    for (const auto& n : g.at("nodes")) {
      SulcusNode node;
      node.id = integer(n, "id", 1, kMaxId);
      node.centroid = vec(n, "centroid");
      node.area_mm2 = number(n, "area_mm2");
      node.vertex_count = integer(n, "vertex_count", 0, kMaxId);
      node.mean_normal = vec(n, "mean_normal");
      node.principal_direction = vec(n, "principal_direction");
      node.extent_mm = number(n, "extent_mm");
      node.depth_mm = number(n, "depth_mm");
      node.parent = integer(n, "parent", 0, kMaxId);
      if (node.id != static_cast<int>(out.nodes.size()) + 1)
        throw InvalidInputError(source + ": sulcus ids are not 1..N in order");
      out.nodes.push_back(node);
    }
    const auto count = static_cast<long long>(out.nodes.size());
    for (const auto& e : g.at("edges")) {
      SulcusEdge edge;
      edge.a = integer(e, "source", 1, std::max(1LL, count));
      edge.b = integer(e, "target", 1, std::max(1LL, count));
      if (count == 0 || edge.a >= edge.b)
        refuse("edge " + std::to_string(edge.a) + "-" + std::to_string(edge.b) +
               " does not join two sulci of the graph with source < target");
      edge.steps = integer(e, "steps", 0, kMaxId);
      edge.gap_mm = number(e, "gap_mm");
      edge.contact_length_mm = number(e, "contact_length_mm");
      edge.pass_depth_mm = number(e, "pass_depth_mm");
      out.edges.push_back(edge);
    }
  } catch (const json::exception& e) {
    refuse(e.what());
  }
  return out;
}

}  // namespace brainmatch::segmentation
