// The sulcus graph's JSON file: what to_json() writes, from_json() reads back, every field.
#include <gtest/gtest.h>

#include <string>

#include "brainmatch/core/error.h"
#include "brainmatch/segmentation/graph.h"

using namespace brainmatch;
using segmentation::SulcusEdge;
using segmentation::SulcusNode;

namespace {

// Three sulci and two edges whose every field differs from the defaults and from each
// other, with values that have no short decimal form.
segmentation::LevelSegmentation three_sulci() {
  segmentation::LevelSegmentation level;
  for (int i = 1; i <= 3; ++i) {
    SulcusNode n;
    n.id = i;
    n.centroid = {i / 3.0, -i * 1.1, 7.0 / i};
    n.area_mm2 = 40.0 + i / 7.0;
    n.vertex_count = 10 * i + 1;
    n.mean_normal = Eigen::Vector3d(1, i, -2).normalized();
    n.principal_direction = Eigen::Vector3d(-i, 2, 0.5).normalized();
    n.extent_mm = 12.0 / i + 0.1;
    n.depth_mm = 3.0 + i / 9.0;
    n.parent = 4 - i;
    level.nodes.push_back(n);
  }
  level.edges.push_back({1, 2, 5, 2.0 / 3.0, 11.0 / 7.0, 1.0 / 9.0});
  level.edges.push_back({2, 3, 12, 18.7, 0.3, 4.25});
  return level;
}

}  // namespace

TEST(GraphJson, ReadsBackEveryFieldItWrote) {
  const auto level = three_sulci();
  const auto g = segmentation::from_json(segmentation::to_json(segmentation::make_graph(level), 3), "test");
  EXPECT_EQ(g.level, 3);
  ASSERT_EQ(g.nodes.size(), level.nodes.size());
  for (std::size_t i = 0; i < g.nodes.size(); ++i) {
    const SulcusNode& a = level.nodes[i];
    const SulcusNode& b = g.nodes[i];
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.centroid, a.centroid);
    EXPECT_EQ(b.area_mm2, a.area_mm2);
    EXPECT_EQ(b.vertex_count, a.vertex_count);
    EXPECT_EQ(b.mean_normal, a.mean_normal);
    EXPECT_EQ(b.principal_direction, a.principal_direction);
    EXPECT_EQ(b.extent_mm, a.extent_mm);
    EXPECT_EQ(b.depth_mm, a.depth_mm);
    EXPECT_EQ(b.parent, a.parent);
  }
  ASSERT_EQ(g.edges.size(), level.edges.size());
  for (std::size_t i = 0; i < g.edges.size(); ++i) {
    const SulcusEdge& a = level.edges[i];
    const SulcusEdge& b = g.edges[i];
    EXPECT_EQ(b.a, a.a);
    EXPECT_EQ(b.b, a.b);
    EXPECT_EQ(b.steps, a.steps);
    EXPECT_EQ(b.gap_mm, a.gap_mm);
    EXPECT_EQ(b.contact_length_mm, a.contact_length_mm);
    EXPECT_EQ(b.pass_depth_mm, a.pass_depth_mm);
  }
}

TEST(GraphJson, RejectsAMissingEdgeFieldNamingTheSource) {
  std::string text = segmentation::to_json(segmentation::make_graph(three_sulci()), 0);
  const auto at = text.find("\"pass_depth_mm\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 15, "\"pass_depth_xx\"");
  try {
    segmentation::from_json(text, "level-0.json");
    FAIL() << "a graph without pass_depth_mm was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("level-0.json: not a brainmatch sulcus graph (", 0), 0u) << e.what();
  }
}

TEST(GraphJson, RejectsSulcusIdsOutOfOrder) {
  auto level = three_sulci();
  level.nodes[1].id = 7;
  level.edges.clear();
  EXPECT_THROW(segmentation::from_json(segmentation::to_json(segmentation::make_graph(level), 0), "g.json"),
               InvalidInputError);
}

TEST(GraphJson, RejectsTextThatIsNotJson) {
  EXPECT_THROW(segmentation::from_json("{\"level\": 0, \"nodes\": [", "g.json"), InvalidInputError);
}

// Found by the graph fuzzer (fuzz/graph_json_fuzz.cpp): an edge naming a sulcus the graph does
// not have was accepted, and numbers too large for an int were converted without a check.
TEST(GraphJson, RejectsEdgesToMissingSulciAndIdsThatAreNotIntegers) {
  const std::string good = segmentation::to_json(segmentation::make_graph(three_sulci()), 0);
  ASSERT_NE(good.find("\"target\": 2"), std::string::npos) << good;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"\"target\": 2", "\"target\": 9"},       // no sulcus 9
      {"\"target\": 2", "\"target\": 1"},       // a loop, or source > target
      {"\"target\": 2", "\"target\": 2.5"},     // not an integer
      {"\"level\": 0", "\"level\": 1e300"},     // beyond int
      {"\"level\": 0", "\"level\": 18446744073709551615"},
      {"\"id\": 1", "\"id\": -1"},
  };
  for (const auto& [from, to] : cases) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    try {
      segmentation::from_json(text, "level-0.json");
      ADD_FAILURE() << to << " was accepted";
    } catch (const InvalidInputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("level-0.json: ", 0), 0u) << e.what();
    }
  }
}
