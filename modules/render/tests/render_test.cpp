#include "brainmatch/render/render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include "brainmatch/core/error.h"
#include "brainmatch/testing/scratch.h"
#include "render_test_util.h"

namespace brainmatch::render {
namespace {

using namespace test;

Rgb red_left_blue_right(const Eigen::Vector3d& p) { return p.x() < 0 ? Rgb{255, 0, 0} : Rgb{0, 0, 255}; }

TEST(RenderSphere, CoversDiscOfAreaPiRSquaredFromEveryView) {
  const auto sphere = icosphere(5, 1.0);
  for (const int k : {1, 2}) {
    RenderOptions o;
    o.supersample = k;
    for (const View v : kAllViews) {
      const Projection proj = fit_projection(sphere, {v}, v, o);
      const double expected = kPi * proj.pixels_per_mm * proj.pixels_per_mm;
      const int covered = count_not(render_view(sphere, {}, v, o), o.background);
      EXPECT_NEAR(covered / expected, 1.0, 0.03) << view_name(v) << " supersample " << k;
    }
  }
}

TEST(RenderSphere, FitsTheBoundingBoxWithTheMargin) {
  RenderOptions o;  // 800 x 600, margin 4 % of 600 = 24 px
  const Projection proj = fit_projection(icosphere(2, 1.0), {View::kLeft}, View::kLeft, o);
  EXPECT_NEAR(proj.pixels_per_mm, (600 - 2 * 24) / 2.0, 1e-9);
}

TEST(RenderSphere, CentreIsBrighterThanNearTheSilhouette) {
  const auto sphere = icosphere(5, 1.0);
  RenderOptions o;
  for (const View v : kAllViews) {
    const RgbImage im = render_view(sphere, {}, v, o);
    const Projection proj = fit_projection(sphere, {v}, v, o);
    const Rgb centre = pixel_at(im, proj.to_pixel({0, 0, 0}));
    const Rgb rim = pixel_at(im, proj.to_pixel(0.93 * proj.right));
    EXPECT_NE(rim, o.background) << view_name(v);
    EXPECT_GT(brightness(centre), brightness(rim) + 100) << view_name(v);
  }
}

TEST(RenderSphere, LeftViewShowsOnlyTheLeftHemisphereAndRightViewOnlyTheRight) {
  const auto sphere = icosphere(5, 1.0);
  const auto colours = colour_by(sphere, red_left_blue_right);
  RenderOptions o;
  for (const View v : {View::kLeft, View::kRight}) {
    const RgbImage im = render_view(sphere, colours, v, o);
    const Projection proj = fit_projection(sphere, {v}, v, o);
    const Eigen::Vector2d c = proj.to_pixel({0, 0, 0});
    const double r = proj.pixels_per_mm;
    int wanted = 0, other = 0;
    for (int y = 0; y < im.height; ++y) {
      for (int x = 0; x < im.width; ++x) {
        const Rgb p = pixel(im, x, y);
        if (p == o.background) continue;
        const bool inner = std::hypot(x + 0.5 - c.x(), y + 0.5 - c.y()) < 0.95 * r;
        const bool red = p.r > p.b, blue = p.b > p.r;
        if (v == View::kLeft ? red : blue) ++wanted;
        if (v == View::kLeft ? blue : red) {
          ++other;
          EXPECT_FALSE(inner) << view_name(v) << " shows the far hemisphere at " << x << "," << y;
        }
      }
    }
    EXPECT_GT(wanted, 0.97 * kPi * r * r) << view_name(v);
    EXPECT_LT(other, 0.005 * kPi * r * r) << view_name(v);  // Gouraud blend on the rim only
  }
}

// Caps where one of +x, +y, +z is the largest coordinate and above 0.6: anterior (+y) red,
// superior (+z) blue, patient's right (+x) green; grey elsewhere.
Rgb anatomical_caps(const Eigen::Vector3d& p) {
  const double top = std::max({p.x(), p.y(), p.z()});
  if (top < 0.6) return {128, 128, 128};
  if (p.y() == top) return {255, 0, 0};
  if (p.z() == top) return {0, 0, 255};
  return {0, 255, 0};
}

char dominant(Rgb c) {
  if (c.r > c.g + 40 && c.r > c.b + 40) return 'A';  // anterior
  if (c.b > c.r + 40 && c.b > c.g + 40) return 'S';  // superior
  if (c.g > c.r + 40 && c.g > c.b + 40) return 'R';  // right
  return '?';
}

TEST(RenderViews, FollowTheAnatomicalConventionsOfEachView) {
  const auto sphere = icosphere(4, 1.0);
  const auto colours = colour_by(sphere, anatomical_caps);
  RenderOptions o;
  o.width = 300;
  o.height = 300;
  // For each view: which cap appears at picture-left, picture-right and picture-top.
  struct Expect {
    View view;
    char left, right, top;
  };
  const Expect expectations[] = {{View::kLeft, 'A', '?', 'S'},  {View::kRight, '?', 'A', 'S'},
                                 {View::kTop, '?', 'R', 'A'},   {View::kBottom, 'R', '?', 'A'},
                                 {View::kFront, 'R', '?', 'S'}, {View::kBack, '?', 'R', 'S'}};
  for (const auto& e : expectations) {
    const RgbImage im = render_view(sphere, colours, e.view, o);
    const double r = 0.85 * fit_projection(sphere, {e.view}, e.view, o).pixels_per_mm;
    const int c = 150;
    const int d = static_cast<int>(r);
    EXPECT_EQ(dominant(pixel(im, c - d, c)), e.left) << view_name(e.view) << " left";
    EXPECT_EQ(dominant(pixel(im, c + d, c)), e.right) << view_name(e.view) << " right";
    EXPECT_EQ(dominant(pixel(im, c, c - d)), e.top) << view_name(e.view) << " top";
  }
}

TEST(RenderGraph, NodeAtFrontPoleIsDrawnAndNodeAtBackPoleIsNot) {
  const auto sphere = icosphere(4, 20.0);
  RenderOptions o;
  o.node_colour = {0, 200, 0};
  const RgbImage plain = render_view(sphere, {}, View::kLeft, o);
  const Projection proj = fit_projection(sphere, {View::kLeft}, View::kLeft, o);

  GraphOverlay front;
  front.nodes = {{-20, 0, 0}};  // the camera looks along +x, so -x faces it
  const RgbImage with_front = render_view(sphere, {}, View::kLeft, o, &front);
  EXPECT_EQ(pixel_at(with_front, proj.to_pixel(front.nodes[0])), o.node_colour);

  GraphOverlay back;
  back.nodes = {{20, 0, 0}};
  const RgbImage with_back = render_view(sphere, {}, View::kLeft, o, &back);
  EXPECT_EQ(with_back.pixels, plain.pixels);
}

TEST(RenderGraph, OccludedNodeIsDrawnThroughTheSurfaceOrFaintWhenAsked) {
  const auto sphere = icosphere(4, 20.0);
  RenderOptions o;
  o.node_colour = {0, 200, 0};
  GraphOverlay back;
  back.nodes = {{20, 0, 0}};
  const Projection proj = fit_projection(sphere, {View::kLeft}, View::kLeft, o);
  const Eigen::Vector2d at = proj.to_pixel(back.nodes[0]);
  const Rgb surface = pixel_at(render_view(sphere, {}, View::kLeft, o), at);

  o.graph_through_surface = true;
  EXPECT_EQ(pixel_at(render_view(sphere, {}, View::kLeft, o, &back), at), o.node_colour);

  o.graph_through_surface = false;
  o.occluded_graph_opacity = 0.5;
  const Rgb faint = pixel_at(render_view(sphere, {}, View::kLeft, o, &back), at);
  const Rgb half = lerp(surface, o.node_colour, 0.5);
  EXPECT_NEAR(faint.r, half.r, 1);
  EXPECT_NEAR(faint.g, half.g, 1);
  EXPECT_NEAR(faint.b, half.b, 1);
}

TEST(RenderGraph, EdgeOnTheVisibleSideIsDrawnAndEdgeBehindIsNot) {
  const auto sphere = icosphere(5, 20.0);
  RenderOptions o;
  o.node_radius_px = 0;  // edges only
  const double c = 20 * std::cos(0.3), s = 20 * std::sin(0.3);
  GraphOverlay g;
  g.nodes = {{-c, -s, 0}, {-c, s, 0}, {c, -s, 0}, {c, s, 0}};
  const Projection proj = fit_projection(sphere, {View::kLeft}, View::kLeft, o);

  g.edges = {{0, 1}};  // front chord, at most 0.9 mm under the surface: within the 2 mm tolerance
  const RgbImage front = render_view(sphere, {}, View::kLeft, o, &g);
  EXPECT_EQ(pixel_at(front, proj.to_pixel({-c, 0, 0}) + Eigen::Vector2d(0, -0.5)), o.edge_colour);

  g.edges = {{2, 3}};
  EXPECT_EQ(render_view(sphere, {}, View::kLeft, o, &g).pixels,
            render_view(sphere, {}, View::kLeft, o).pixels);
}

TEST(RenderDeterminism, SameInputsGiveIdenticalPixels) {
  const auto sphere = icosphere(4, 30.0);
  const auto colours = colour_by(sphere, red_left_blue_right);
  GraphOverlay g;
  g.nodes = {{-30, 0, 0}, {0, 30, 0}, {0, 0, 30}};
  g.edges = {{0, 1}, {1, 2}, {2, 0}};
  for (const bool flat : {false, true}) {
    RenderOptions o;
    o.flat_shading = flat;
    const RgbImage a = render_views(sphere, colours, {View::kLeft, View::kTop}, o, &g);
    const RgbImage b = render_views(sphere, colours, {View::kLeft, View::kTop}, o, &g);
    EXPECT_EQ(a.pixels, b.pixels);
    EXPECT_EQ(encode_png(a), encode_png(b));
  }
}

// Three nodes on the sphere of radius 30 (on the -x, +y and +z axes), joined in a triangle.
GraphOverlay triangle_on_sphere_of_30() {
  GraphOverlay g;
  g.nodes = {{-30, 0, 0}, {0, 30, 0}, {0, 0, 30}};
  g.edges = {{0, 1}, {1, 2}, {2, 0}};
  return g;
}

TEST(RenderPictures, EachPictureEqualsItsOwnRender) {
  const auto sphere = icosphere(4, 30.0);
  const GraphOverlay g = triangle_on_sphere_of_30();
  const std::vector<View> views{View::kLeft, View::kTop, View::kFront};
  for (const bool flat : {false, true}) {
    RenderOptions o;
    o.width = 200;
    o.height = 160;
    o.flat_shading = flat;
    RenderOptions with_graph = o;
    with_graph.occluded_graph_opacity = 0.4;
    with_graph.node_radius_px = 7;
    const std::vector<Picture> pictures{{colour_by(sphere, red_left_blue_right), o, nullptr},
                                        {{}, with_graph, &g},
                                        {colour_by(sphere, anatomical_caps), o, &g}};
    const auto images = render_pictures(sphere, views, pictures);
    ASSERT_EQ(images.size(), pictures.size());
    for (std::size_t p = 0; p < pictures.size(); ++p) {
      EXPECT_EQ(
          images[p].pixels,
          render_views(sphere, pictures[p].colours, views, pictures[p].options, pictures[p].graph).pixels)
          << "picture " << p << (flat ? " flat" : " Gouraud");
    }
  }
}

TEST(RenderPictures, RejectsPicturesWithDifferentSurfaceOptions) {
  const auto sphere = icosphere(2, 1.0);
  RenderOptions a, b;
  b.supersample = 1;
  EXPECT_THROW(render_pictures(sphere, {View::kLeft}, {{{}, a, nullptr}, {{}, b, nullptr}}),
               InvalidInputError);
  EXPECT_THROW(render_pictures(sphere, {View::kLeft}, {}), InvalidInputError);
}

TEST(Rasterisation, KeptRasterisationDrawsLaterPicturesLikeTheirOwnRender) {
  const auto sphere = icosphere(4, 30.0);
  const GraphOverlay g = triangle_on_sphere_of_30();
  const std::vector<View> views{View::kLeft, View::kRight, View::kTop};
  RenderOptions o;
  o.width = 180;
  o.height = 140;
  Rasterisation kept(sphere, views, o);
  const Rasterisation moved = std::move(kept);  // what a pipeline keeps until the colours are known
  RenderOptions with_graph = o;
  with_graph.occluded_graph_opacity = 0.35;
  for (const auto& colours : {colour_by(sphere, red_left_blue_right), colour_by(sphere, anatomical_caps)}) {
    for (int twice = 0; twice < 2; ++twice) {
      const auto images = moved.render({{colours, o, nullptr}, {colours, with_graph, &g}});
      ASSERT_EQ(images.size(), 2u);
      EXPECT_EQ(images[0].pixels, render_views(sphere, colours, views, o).pixels);
      EXPECT_EQ(images[1].pixels, render_views(sphere, colours, views, with_graph, &g).pixels);
    }
  }
  // The red-left / blue-right sphere seen from the left is red at the centre of the first view.
  const auto left = moved.render({{colour_by(sphere, red_left_blue_right), o, nullptr}}).front();
  const std::size_t centre = (static_cast<std::size_t>(o.height / 2) * left.width + o.width / 2) * 3;
  EXPECT_GT(left.pixels[centre], 150);
  EXPECT_LT(left.pixels[centre + 2], 60);
}

TEST(Rasterisation, RejectsPicturesWithOtherSurfaceOptionsOrColourCounts) {
  const auto sphere = icosphere(2, 1.0);
  RenderOptions o;
  const Rasterisation r(sphere, {View::kLeft}, o);
  RenderOptions bigger = o;
  bigger.width += 10;
  EXPECT_THROW(r.render({{{}, bigger, nullptr}}), InvalidInputError);
  EXPECT_THROW(r.render({{std::vector<Rgb>(3), o, nullptr}}), InvalidInputError);
  EXPECT_THROW(r.render({}), InvalidInputError);
  EXPECT_THROW(Rasterisation(sphere, {}, o), InvalidInputError);
  auto broken = sphere;
  broken.faces.push_back({0, 1, static_cast<int>(sphere.vertices.size())});
  EXPECT_THROW(Rasterisation(broken, {View::kLeft}, o), InvalidInputError);
}

TEST(RenderViews, WidthIsTheSumOfTheViewsAndEachSliceIsThatView) {
  const auto sphere = icosphere(3, 1.0);
  RenderOptions o;
  o.width = 200;
  o.height = 150;
  const std::vector<View> views = {View::kLeft, View::kRight, View::kTop};
  const RgbImage all = render_views(sphere, {}, views, o);
  EXPECT_EQ(all.width, 3 * o.width);
  EXPECT_EQ(all.height, o.height);
  std::vector<RgbImage> singles;
  singles.reserve(views.size());
  for (const View v : views) singles.push_back(render_view(sphere, {}, v, o));  // a sphere: same scale
  EXPECT_EQ(all.pixels, hstack(singles).pixels);
}

TEST(RenderViews, ShareOneScaleSoSizesCompare) {
  mesh::TriangleMesh ellipsoid = icosphere(3, 1.0);
  for (auto& v : ellipsoid.vertices) v.y() *= 3;  // long anterior-posterior axis
  const RenderOptions o;
  const std::vector<View> views = {View::kLeft, View::kFront};
  const double left = fit_projection(ellipsoid, views, View::kLeft, o).pixels_per_mm;
  EXPECT_DOUBLE_EQ(left, fit_projection(ellipsoid, views, View::kFront, o).pixels_per_mm);
  EXPECT_LT(left, fit_projection(ellipsoid, {View::kFront}, View::kFront, o).pixels_per_mm);
}

TEST(RenderSurface, SharedEdgesLeaveNoCracks) {
  // A jittered grid facing the camera of View::kFront (normal +y), seen at one sample per pixel.
  mesh::TriangleMesh grid;
  const int n = 40;
  unsigned state = 12345;
  const auto jitter = [&state]() {
    state = state * 1103515245u + 12345u;
    return ((state >> 8) % 1000) / 1000.0 * 0.6 - 0.3;
  };
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const bool border = i == 0 || j == 0 || i == n || j == n;
      grid.vertices.push_back({i + (border ? 0 : jitter()), 0, j + (border ? 0 : jitter())});
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + n + 1;
      // Seen from the front (+y), x points to picture-left and z up: CCW is a, a+1, b.
      grid.faces.push_back({a, a + 1, b + 1});
      grid.faces.push_back({a, b + 1, b});
    }
  }
  RenderOptions o;
  o.supersample = 1;
  o.ambient = 1;  // flat colour
  o.width = o.height = 421;
  const RgbImage im = render_view(grid, {}, View::kFront, o);
  const Projection proj = fit_projection(grid, {View::kFront}, View::kFront, o);
  const Eigen::Vector2d lo = proj.to_pixel({n, 0, n}), hi = proj.to_pixel({0, 0, 0});
  int holes = 0, covered = 0;
  for (int y = static_cast<int>(lo.y()) + 1; y < static_cast<int>(hi.y()) - 1; ++y) {
    for (int x = static_cast<int>(lo.x()) + 1; x < static_cast<int>(hi.x()) - 1; ++x) {
      holes += pixel(im, x, y) == o.background;
      ++covered;
    }
  }
  EXPECT_GT(covered, 300 * 300);
  EXPECT_EQ(holes, 0);
}

TEST(RenderSurface, BackFacesAreCulledUnlessTwoSided) {
  mesh::TriangleMesh tri;
  tri.vertices = {{0, -1, -1}, {0, 1, -1}, {0, 0, 1}};
  tri.faces = {{0, 1, 2}};  // normal +x: faces View::kRight, turns its back to View::kLeft
  RenderOptions o;
  EXPECT_GT(count_not(render_view(tri, {}, View::kRight, o), o.background), 1000);
  EXPECT_EQ(count_not(render_view(tri, {}, View::kLeft, o), o.background), 0);
  o.cull_back_faces = false;
  EXPECT_GT(count_not(render_view(tri, {}, View::kLeft, o), o.background), 1000);
}

TEST(RenderSurface, FlatShadingPaintsEachFaceTheMajorityVertexColour) {
  const auto sphere = icosphere(4, 1.0);
  RenderOptions o;
  o.flat_shading = true;
  o.supersample = 1;
  const RgbImage im = render_view(sphere, colour_by(sphere, red_left_blue_right), View::kFront, o);
  int mixed = 0, red = 0, blue = 0;
  for (int y = 0; y < im.height; ++y) {
    for (int x = 0; x < im.width; ++x) {
      const Rgb p = pixel(im, x, y);
      if (p == o.background) continue;
      if (p.g == 0 && p.b == 0) {
        ++red;
      } else if (p.r == 0 && p.g == 0) {
        ++blue;
      } else {
        ++mixed;
      }
    }
  }
  EXPECT_EQ(mixed, 0);
  EXPECT_GT(red, 1000);
  EXPECT_GT(blue, 1000);

  mesh::TriangleMesh tri;
  tri.vertices = {{0, -1, -1}, {0, 1, -1}, {0, 0, 1}};
  tri.faces = {{0, 1, 2}};
  o.ambient = 1;
  const RgbImage one = render_view(tri, {{0, 0, 255}, {255, 0, 0}, {0, 0, 255}}, View::kRight, o);
  EXPECT_GT(count_not(one, o.background), 1000);
  for (std::size_t i = 0; i < one.pixels.size(); i += 3) {
    const Rgb p{one.pixels[i], one.pixels[i + 1], one.pixels[i + 2]};
    EXPECT_TRUE((p == o.background || p == Rgb{0, 0, 255}));
  }
}

TEST(RenderEdgeCases, EmptyMeshGivesTheBackground) {
  RenderOptions o;
  o.width = 40;
  o.height = 30;
  const RgbImage im = render_view(mesh::TriangleMesh{}, {}, View::kTop, o);
  EXPECT_EQ(im.width, 40);
  EXPECT_EQ(count_not(im, o.background), 0);
}
TEST(Hstack, PlacesPicturesSideBySideAndPadsShortOnesWhite) {
  RgbImage a(2, 3), b(4, 1);
  std::fill(b.pixels.begin(), b.pixels.end(), std::uint8_t{7});
  const RgbImage s = hstack({a, b});
  EXPECT_EQ(s.width, 6);
  EXPECT_EQ(s.height, 3);
  EXPECT_EQ(pixel(s, 0, 2), (Rgb{0, 0, 0}));
  EXPECT_EQ(pixel(s, 2, 0), (Rgb{7, 7, 7}));
  EXPECT_EQ(pixel(s, 2, 1), (Rgb{255, 255, 255}));
}

// Draws the demo scene (a torus in 8 label sectors, two spheres, a graph over them) into a
// scratch folder and checks what a person would look for: every sector colour and the
// left sphere's colour are shown, the nodes sit where the camera puts them, those on the far
// side are faint, and the files hold the pictures' PNG bytes.
TEST(RenderDemo, DrawsTorusSectorsSpheresAndGraphWhereTheCameraPutsThem) {
  mesh::TriangleMesh scene = torus(40, 12, 160, 60, {0, 0, 0});
  const int torus_vertices = scene.vertex_count();
  for (const double cx : {-25.0, 25.0}) {
    const auto ball = icosphere(4, 14.0);
    const int base = scene.vertex_count();
    for (const auto& v : ball.vertices) scene.vertices.push_back(v + Eigen::Vector3d(cx, 0, 30));
    for (const auto& f : ball.faces) scene.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  }
  std::vector<Rgb> colours;
  GraphOverlay g;
  const int sectors = 8;
  for (int i = 0; i < scene.vertex_count(); ++i) {
    const Eigen::Vector3d& p = scene.vertices[i];
    if (i < torus_vertices) {
      const double angle = std::atan2(p.y(), p.x()) + kPi;
      colours.push_back(label_colour(1 + static_cast<int>(angle / (2 * kPi) * sectors) % sectors));
    } else {
      colours.push_back(label_colour(p.x() < 0 ? 9 : 0));
    }
  }
  for (int s = 0; s < sectors; ++s) {
    const double angle = (s + 0.5) * 2 * kPi / sectors - kPi;
    g.nodes.push_back({52 * std::cos(angle), 52 * std::sin(angle), 0});  // outer equator
    g.edges.push_back({s, (s + 1) % sectors});
  }
  g.nodes.push_back({-25, 0, 44});
  g.nodes.push_back({25, 0, 44});
  g.edges.push_back({sectors, sectors + 1});
  g.edges.push_back({sectors, 0});
  g.node_colours.assign(g.nodes.size(), Rgb{255, 255, 255});
  g.node_colours[0] = {255, 0, 0};
  RenderOptions o;
  o.width = 480;
  o.height = 360;
  o.occluded_graph_opacity = 0.25;
  const std::vector<View> views = {View::kLeft, View::kTop, View::kFront};
  const RgbImage im = render_views(scene, colours, views, o, &g);
  ASSERT_EQ(im.width, 3 * o.width);
  ASSERT_EQ(im.height, o.height);

  // Every sector's colour and the left sphere's (label 9) appear, as the views' lit shades:
  // count pixels whose hue (channel order and ratios) is that of the label colour.
  const auto shade_of = [](Rgb p, Rgb c) {
    const double s = static_cast<double>(p.r + p.g + p.b) / std::max(1, c.r + c.g + c.b);
    return s > 0.3 && std::abs(p.r - s * c.r) < 6 && std::abs(p.g - s * c.g) < 6 &&
           std::abs(p.b - s * c.b) < 6;
  };
  for (int label = 1; label <= 9; ++label) {
    int n = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) n += shade_of(pixel(im, x, y), label_colour(label));
    EXPECT_GT(n, 200) << "label " << label << " is not shown";
  }
  // In the left view node 3 (white, x = +48) lies straight behind node 0 (red, x = -48), hidden
  // by the torus: node 0 is drawn opaque, node 3 over it at occluded_graph_opacity. Node 7
  // (white, facing the camera) is drawn opaque over the hidden node 4 behind it.
  const Projection left = fit_projection(scene, views, View::kLeft, o);
  EXPECT_EQ(pixel_at(im, left.to_pixel(g.nodes[0])), lerp(Rgb{255, 0, 0}, Rgb{255, 255, 255}, 0.25));
  EXPECT_EQ(pixel_at(im, left.to_pixel(g.nodes[7])), (Rgb{255, 255, 255}));
  EXPECT_LT((left.to_pixel(g.nodes[0]) - left.to_pixel(g.nodes[3])).norm(), 1e-9);

  // For a person to look at while the test runs; the bytes are the picture's own.
  brainmatch::testing::ScratchDir dir;
  write_png(dir / "demo.png", im);
  const auto sphere = icosphere(5, 1.0);
  RenderOptions small;
  small.width = small.height = 300;
  const RgbImage caps = render_views(sphere, colour_by(sphere, anatomical_caps), kAllViews, small);
  write_png(dir / "sphere.png", caps);
  for (const auto& [name, picture] :
       {std::pair<const char*, const RgbImage*>{"demo.png", &im}, {"sphere.png", &caps}}) {
    std::ifstream in(dir / name, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(bytes, encode_png(*picture)) << name;
  }
}

}  // namespace
}  // namespace brainmatch::render
