#pragma once
// What the render module's sources share: the fixed-point constants, the scene box, and the
// buffers one view is rasterised into and drawn in (internal, not installed).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "brainmatch/core/colour.h"
#include "brainmatch/render/render.h"

namespace brainmatch::render::detail {

constexpr std::int64_t kSubpixel = 256;  // fixed-point steps per sample (8 bits)
constexpr std::int64_t kHalfSample = kSubpixel / 2;
constexpr int kMaxSide = 16384;
constexpr int kMaxSamplesPerSide = 32768;  // keeps edge-function products far inside int64

struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
};

// The points' axis-aligned bounding box (zero for none).
Box bounding_box(const std::vector<Eigen::Vector3d>& points);

// The camera of `view` when the scale fits `box` in every one of `views`.
Projection fit(const Box& box, const std::vector<View>& views, View view, const RenderOptions& o);

// Box the camera fits: the mesh, or the graph nodes when the mesh is empty.
Box scene_box(const mesh::TriangleMesh& mesh, const GraphOverlay* graph);

// Data shared by all views and pictures of one rasterisation.
struct Scene {
  const mesh::TriangleMesh& mesh;
  std::vector<Eigen::Vector3d> normals;  // unit vertex normals (Gouraud only)
};

struct ScreenVertex {
  std::int64_t x = 0;  // fixed point, sample units * kSubpixel
  std::int64_t y = 0;
  double z = 0;  // mm along forward
};

// The surface rasterised in one view at supersampled resolution: the nearest depth (mm along
// the view direction) and the face seen at every sample (-1: background). Shading reads the
// colours from it afterwards, so pictures that differ only in colours and graph share it.
struct Coverage {
  int w = 0;
  int h = 0;
  std::vector<float> depth;
  std::vector<int> face;
};

// The mesh's vertices in one view at the coverage's (supersampled) resolution; cheap next to
// the rasterisation, so kept only while a view is drawn.
using ScreenVertices = std::vector<ScreenVertex>;

// A picture being drawn: colour bytes per sample over the surface's depth buffer.
struct Frame {
  int w = 0;
  int h = 0;
  std::vector<std::uint8_t> rgb;
  const std::vector<float>* depth = nullptr;  // the coverage's

  // Sized like the coverage and filled with the background (the buffer is reused).
  void clear(const Coverage& coverage, Rgb bg) {
    w = coverage.w;
    h = coverage.h;
    depth = &coverage.depth;
    rgb.resize(static_cast<std::size_t>(w) * h * 3);
    for (std::size_t i = 0; i < rgb.size(); i += 3) {
      rgb[i] = bg.r;
      rgb[i + 1] = bg.g;
      rgb[i + 2] = bg.b;
    }
  }
  void blend(int x, int y, Rgb c, double alpha) {
    std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * w + x) * 3];
    if (alpha >= 1) {
      p[0] = c.r;
      p[1] = c.g;
      p[2] = c.b;
      return;
    }
    const Rgb mixed = lerp(Rgb{p[0], p[1], p[2]}, c, alpha);
    p[0] = mixed.r;
    p[1] = mixed.g;
    p[2] = mixed.b;
  }
};

// Unit vertex normals, area-weighted (zero for an isolated vertex).
std::vector<Eigen::Vector3d> vertex_normals(const mesh::TriangleMesh& mesh);

// Fills `sv` (its buffer is reused from view to view).
void project_vertices(const mesh::TriangleMesh& mesh, const Projection& proj, const RenderOptions& o,
                      ScreenVertices& sv);

// Fills `cov` from the vertices `sv` projected in its view.
void rasterise_surface(const mesh::TriangleMesh& mesh, const ScreenVertices& sv, const RenderOptions& o,
                       Coverage& cov);

// Colours every covered sample from the face seen there: Gouraud (lit vertex colours,
// barycentric weights from the same edge functions as the rasteriser) or flat.
void shade_surface(const Scene& scene, const std::vector<Rgb>& colours, const Coverage& cov,
                   const ScreenVertices& sv, const Projection& proj, const RenderOptions& o, Frame& frame);

// Draws the graph's edges, then its nodes, over the frame (occlusion from its depth buffer).
void draw_graph(const GraphOverlay& g, const Projection& proj, const RenderOptions& o, Frame& frame);

// Box filter k x k samples into the output at column offset x_offset.
void downsample(const Frame& frame, int k, RgbImage& out, int x_offset);

}  // namespace brainmatch::render::detail
