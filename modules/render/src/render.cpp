// The renderer's entry points: option checks, the kept Rasterisation, render_pictures /
// render_views / render_view and hstack.
#include "brainmatch/render/render.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "brainmatch/core/error.h"
#include "detail.h"

namespace brainmatch::render {

using namespace detail;

namespace {

bool finite(double v) { return std::isfinite(v); }

void check_picture(const mesh::TriangleMesh& mesh, const std::vector<Rgb>& colours,
                   const RenderOptions& options, const GraphOverlay* graph) {
  options.validate();
  if (graph != nullptr) graph->validate();
  if (!colours.empty() && colours.size() != mesh.vertices.size()) {
    throw InvalidInputError("render: vertex_colours has " + std::to_string(colours.size()) + " entries for " +
                            std::to_string(mesh.vertices.size()) +
                            " vertices (give one per vertex, or none)");
  }
}

void check_mesh(const mesh::TriangleMesh& mesh) {
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw InvalidInputError("render: vertex " + std::to_string(i) + " is not finite");
    }
  }
  const int n = mesh.vertex_count();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (const int v : mesh.faces[f]) {
      if (v < 0 || v >= n) {
        throw InvalidInputError("render: face " + std::to_string(f) + " refers to vertex " +
                                std::to_string(v) + " of " + std::to_string(n));
      }
    }
  }
}

bool same_surface_options(const RenderOptions& o, const RenderOptions& first) {
  return o.width == first.width && o.height == first.height && o.background == first.background &&
         o.margin_fraction == first.margin_fraction && o.flat_shading == first.flat_shading &&
         o.ambient == first.ambient && o.supersample == first.supersample &&
         o.cull_back_faces == first.cull_back_faces;
}

}  // namespace

void RenderOptions::validate() const {
  if (width <= 0 || width > kMaxSide) throw InvalidInputError("RenderOptions: width must lie in 1..16384");
  if (height <= 0 || height > kMaxSide) throw InvalidInputError("RenderOptions: height must lie in 1..16384");
  if (supersample < 1 || supersample > 8)
    throw InvalidInputError("RenderOptions: supersample must lie in 1..8");
  if (width * supersample > kMaxSamplesPerSide || height * supersample > kMaxSamplesPerSide) {
    throw InvalidInputError("RenderOptions: width and height times supersample must not exceed 32768");
  }
  if (!(margin_fraction >= 0 && margin_fraction < 0.5)) {
    throw InvalidInputError("RenderOptions: margin_fraction must lie in [0, 0.5)");
  }
  if (!(ambient >= 0 && ambient <= 1)) throw InvalidInputError("RenderOptions: ambient must lie in [0, 1]");
  if (!(node_radius_px >= 0 && finite(node_radius_px))) {
    throw InvalidInputError("RenderOptions: node_radius_px must be finite and >= 0");
  }
  if (!(node_outline_px >= 0 && finite(node_outline_px))) {
    throw InvalidInputError("RenderOptions: node_outline_px must be finite and >= 0");
  }
  if (!(edge_width_px >= 0 && finite(edge_width_px))) {
    throw InvalidInputError("RenderOptions: edge_width_px must be finite and >= 0");
  }
  if (!(occlusion_tolerance_mm >= 0 && finite(occlusion_tolerance_mm))) {
    throw InvalidInputError("RenderOptions: occlusion_tolerance_mm must be finite and >= 0");
  }
  if (!(occluded_graph_opacity >= 0 && occluded_graph_opacity <= 1)) {
    throw InvalidInputError("RenderOptions: occluded_graph_opacity must lie in [0, 1]");
  }
}

struct Rasterisation::Data {
  Scene scene;
  std::vector<View> views;
  RenderOptions options;           // its surface fields are the ones that count
  Box box;                         // the mesh's, which the camera fits
  std::vector<Coverage> coverage;  // one per view
};

Rasterisation::Rasterisation(const mesh::TriangleMesh& mesh, std::vector<View> views,
                             const RenderOptions& options) {
  if (views.empty()) throw InvalidInputError("render_views: give at least one view");
  options.validate();
  if (views.size() > static_cast<std::size_t>(kMaxSide / options.width)) {
    throw InvalidInputError("render_views: views.size() * width must not exceed 16384");
  }
  check_mesh(mesh);
  data_ = std::make_unique<Data>(
      Data{Scene{mesh, {}}, std::move(views), options, bounding_box(mesh.vertices), {}});
  Data& d = *data_;
  if (!options.flat_shading) d.scene.normals = vertex_normals(mesh);
  d.coverage.resize(d.views.size());
  ScreenVertices sv;
  for (std::size_t v = 0; v < d.views.size(); ++v) {
    project_vertices(mesh, fit(d.box, d.views, d.views[v], options), options, sv);
    rasterise_surface(mesh, sv, options, d.coverage[v]);
  }
}

Rasterisation::~Rasterisation() = default;
Rasterisation::Rasterisation(Rasterisation&&) noexcept = default;
Rasterisation& Rasterisation::operator=(Rasterisation&&) noexcept = default;

std::vector<RgbImage> Rasterisation::render(const std::vector<Picture>& pictures) const {
  if (pictures.empty()) throw InvalidInputError("render_pictures: give at least one picture");
  const Data& d = *data_;
  const mesh::TriangleMesh& mesh = d.scene.mesh;
  for (const Picture& p : pictures) {
    check_picture(mesh, p.colours, p.options, p.graph);
    if (!same_surface_options(p.options, d.options)) {
      throw InvalidInputError(
          "render_pictures: the pictures must share the surface options (size, background, margin, shading, "
          "ambient, supersample, back-face culling); only colours and graph settings may differ");
    }
  }
  std::vector<std::vector<Rgb>> colours;
  colours.reserve(pictures.size());
  for (const Picture& p : pictures) {
    colours.push_back(p.colours.empty() ? std::vector<Rgb>(mesh.vertices.size(), kUnlabelledColour)
                                        : p.colours);
  }
  const int k = d.options.supersample;
  const int width = d.options.width;
  std::vector<RgbImage> out;
  for (std::size_t p = 0; p < pictures.size(); ++p) {
    out.emplace_back(width * static_cast<int>(d.views.size()), d.options.height);
  }
  // The camera fits the mesh (the same for every picture), or each picture's graph when the
  // mesh is empty (then there is no surface to share).
  std::vector<Box> boxes;
  boxes.reserve(pictures.size());
  for (const Picture& p : pictures) boxes.push_back(mesh.vertices.empty() ? scene_box(mesh, p.graph) : d.box);
  ScreenVertices sv;
  Frame frame;
  for (std::size_t v = 0; v < d.views.size(); ++v) {
    project_vertices(mesh, fit(d.box, d.views, d.views[v], d.options), d.options, sv);
    for (std::size_t p = 0; p < pictures.size(); ++p) {
      const Picture& pic = pictures[p];
      const Projection proj = fit(boxes[p], d.views, d.views[v], pic.options);
      frame.clear(d.coverage[v], d.options.background);
      shade_surface(d.scene, colours[p], d.coverage[v], sv, proj, pic.options, frame);
      if (pic.graph != nullptr) draw_graph(*pic.graph, proj, pic.options, frame);
      downsample(frame, k, out[p], static_cast<int>(v) * width);
    }
  }
  return out;
}

std::vector<RgbImage> render_pictures(const mesh::TriangleMesh& mesh, const std::vector<View>& views,
                                      const std::vector<Picture>& pictures) {
  if (pictures.empty()) throw InvalidInputError("render_pictures: give at least one picture");
  return Rasterisation(mesh, views, pictures.front().options).render(pictures);
}

RgbImage render_views(const mesh::TriangleMesh& mesh, const std::vector<Rgb>& vertex_colours,
                      const std::vector<View>& views, const RenderOptions& options,
                      const GraphOverlay* graph) {
  return std::move(render_pictures(mesh, views, {Picture{vertex_colours, options, graph}}).front());
}

RgbImage render_view(const mesh::TriangleMesh& mesh, const std::vector<Rgb>& vertex_colours, View view,
                     const RenderOptions& options, const GraphOverlay* graph) {
  return render_views(mesh, vertex_colours, {view}, options, graph);
}

RgbImage hstack(const std::vector<RgbImage>& images) {
  int width = 0, height = 0;
  for (const auto& im : images) {
    if (im.width < 0 || im.height < 0 ||
        im.pixels.size() != static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height) * 3) {
      throw InvalidInputError("hstack: an image's pixel buffer does not match its width and height");
    }
    width += im.width;
    height = std::max(height, im.height);
  }
  RgbImage out(width, height);
  std::fill(out.pixels.begin(), out.pixels.end(), std::uint8_t{255});
  int x0 = 0;
  for (const auto& im : images) {
    if (im.width == 0) continue;
    for (int y = 0; y < im.height; ++y) {
      std::copy_n(&im.pixels[static_cast<std::size_t>(y) * im.width * 3],
                  static_cast<std::size_t>(im.width) * 3,
                  &out.pixels[(static_cast<std::size_t>(y) * width + x0) * 3]);
    }
    x0 += im.width;
  }
  return out;
}

RgbImage vstack(const std::vector<RgbImage>& images) {
  int width = 0, height = 0;
  for (const auto& im : images) {
    if (im.width < 0 || im.height < 0 ||
        im.pixels.size() != static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height) * 3) {
      throw InvalidInputError("vstack: an image's pixel buffer does not match its width and height");
    }
    width = std::max(width, im.width);
    height += im.height;
  }
  RgbImage out(width, height);
  std::fill(out.pixels.begin(), out.pixels.end(), std::uint8_t{255});
  int y0 = 0;
  for (const auto& im : images) {
    for (int y = 0; y < im.height; ++y)
      std::copy_n(&im.pixels[static_cast<std::size_t>(y) * im.width * 3], static_cast<std::size_t>(im.width) * 3,
                  &out.pixels[(static_cast<std::size_t>(y0 + y) * width) * 3]);
    y0 += im.height;
  }
  return out;
}

}  // namespace brainmatch::render
