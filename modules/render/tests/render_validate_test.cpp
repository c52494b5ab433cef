// The renderer's input checks: one EXPECT_THROW per bad option, colour count, face, vertex,
// graph field and view list.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/render/render.h"
#include "render_test_util.h"

namespace brainmatch::render {
namespace {

using namespace test;

TEST(RenderValidate, RejectsNonPositiveWidth) {
  RenderOptions o;
  o.width = 0;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o.width = -5;
  EXPECT_THROW(render_view(icosphere(1, 1.0), {}, View::kLeft, o), InvalidInputError);
}

TEST(RenderValidate, RejectsNonPositiveHeight) {
  RenderOptions o;
  o.height = 0;
  EXPECT_THROW(o.validate(), InvalidInputError);
}

TEST(RenderValidate, RejectsSupersampleOutsideOneToEight) {
  RenderOptions o;
  o.supersample = 0;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o.supersample = 9;
  EXPECT_THROW(o.validate(), InvalidInputError);
}

TEST(RenderValidate, RejectsAmbientOutsideZeroToOne) {
  RenderOptions o;
  o.ambient = 1.5;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o.ambient = std::nan("");
  EXPECT_THROW(o.validate(), InvalidInputError);
}

TEST(RenderValidate, RejectsNegativeSizesAndOpacityAboveOne) {
  RenderOptions o;
  o.edge_width_px = -1;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = {};
  o.node_radius_px = -1;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = {};
  o.occlusion_tolerance_mm = -1;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = {};
  o.occluded_graph_opacity = 1.5;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = {};
  o.margin_fraction = 0.5;
  EXPECT_THROW(o.validate(), InvalidInputError);
}

TEST(RenderValidate, RejectsVertexColourCountMismatch) {
  const auto sphere = icosphere(1, 1.0);
  EXPECT_THROW(render_view(sphere, {Rgb{1, 2, 3}}, View::kLeft), InvalidInputError);
}

TEST(RenderValidate, RejectsFaceIndexOutOfRange) {
  auto sphere = icosphere(1, 1.0);
  sphere.faces.push_back({0, 1, sphere.vertex_count()});
  EXPECT_THROW(render_view(sphere, {}, View::kLeft), InvalidInputError);
}

TEST(RenderValidate, RejectsNonFiniteVertex) {
  auto sphere = icosphere(1, 1.0);
  sphere.vertices[3].x() = std::nan("");
  EXPECT_THROW(render_view(sphere, {}, View::kLeft), InvalidInputError);
}

TEST(RenderValidate, RejectsGraphEdgeOutOfRange) {
  GraphOverlay g;
  g.nodes = {{0, 0, 0}};
  g.edges = {{0, 1}};
  EXPECT_THROW(g.validate(), InvalidInputError);
  EXPECT_THROW(render_view(icosphere(1, 1.0), {}, View::kLeft, {}, &g), InvalidInputError);
}

TEST(RenderValidate, RejectsGraphNodeColourCountMismatch) {
  GraphOverlay g;
  g.nodes = {{0, 0, 0}, {1, 0, 0}};
  g.node_colours = {Rgb{1, 2, 3}};
  EXPECT_THROW(g.validate(), InvalidInputError);
}

TEST(RenderValidate, RejectsEmptyViewList) {
  EXPECT_THROW(render_views(icosphere(1, 1.0), {}, {}), InvalidInputError);
}
}  // namespace
}  // namespace brainmatch::render
