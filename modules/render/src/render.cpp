#include "brainmatch/render/render.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include "brainmatch/core/error.h"

namespace brainmatch::render {
namespace {

constexpr std::int64_t kSubpixel = 256;  // fixed-point steps per sample (8 bits)
constexpr std::int64_t kHalfSample = kSubpixel / 2;
constexpr int kMaxSide = 16384;
constexpr int kMaxSamplesPerSide = 32768;  // keeps edge-function products far inside int64
constexpr Rgb kUnlabelled{210, 210, 210};

bool finite(double v) { return std::isfinite(v); }

// clamp(lround(v), 0, 255) without the library call (it showed in profiles of the QC pictures):
// rounds halves away from zero like lround; v - floor(v) is exact in this range.
std::uint8_t to_byte(double v) {
  if (!(v > 0)) return 0;  // also NaN
  if (v >= 255) return 255;
  auto i = static_cast<int>(v);
  if (v - i >= 0.5) ++i;
  return static_cast<std::uint8_t>(i);
}

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

// Camera frame of a view; right x up = -forward (right-handed, z towards the viewer).
void view_frame(View view, Eigen::Vector3d& right, Eigen::Vector3d& up, Eigen::Vector3d& forward) {
  forward = {1, 0, 0};  // View::kLeft
  up = {0, 0, 1};
  switch (view) {
    case View::kLeft:
      break;
    case View::kRight:
      forward = {-1, 0, 0};
      break;
    case View::kTop:
      forward = {0, 0, -1};
      up = {0, 1, 0};
      break;
    case View::kBottom:
      forward = {0, 0, 1};
      up = {0, 1, 0};
      break;
    case View::kFront:
      forward = {0, -1, 0};
      break;
    case View::kBack:
      forward = {0, 1, 0};
      break;
  }
  right = forward.cross(up);
}

struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
};

Box bounding_box(const std::vector<Eigen::Vector3d>& points) {
  Box box;
  if (points.empty()) return box;
  box.lo = box.hi = points.front();
  for (const auto& p : points) {
    box.lo = box.lo.cwiseMin(p);
    box.hi = box.hi.cwiseMax(p);
  }
  return box;
}

Projection fit(const Box& box, const std::vector<View>& views, View view, const RenderOptions& o) {
  const Eigen::Vector3d dims = box.hi - box.lo;
  const double margin = o.margin_fraction * std::min(o.width, o.height);
  const double usable_w = o.width - 2 * margin;
  const double usable_h = o.height - 2 * margin;
  double scale = std::numeric_limits<double>::infinity();
  for (const View v : views) {
    Eigen::Vector3d r, u, f;
    view_frame(v, r, u, f);
    const double ext_r = r.cwiseAbs().dot(dims);
    const double ext_u = u.cwiseAbs().dot(dims);
    if (ext_r > 0) scale = std::min(scale, usable_w / ext_r);
    if (ext_u > 0) scale = std::min(scale, usable_h / ext_u);
  }
  Projection p;
  view_frame(view, p.right, p.up, p.forward);
  p.centre = 0.5 * (box.lo + box.hi);
  p.pixels_per_mm = std::isfinite(scale) ? scale : 1.0;  // a single point: any scale fits
  p.width = o.width;
  p.height = o.height;
  return p;
}

// Box the camera fits: the mesh, or the graph nodes when the mesh is empty.
Box scene_box(const mesh::TriangleMesh& mesh, const GraphOverlay* graph) {
  if (!mesh.vertices.empty() || graph == nullptr) return bounding_box(mesh.vertices);
  return bounding_box(graph->nodes);
}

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

// Data shared by all views and pictures of one rasterisation.
struct Scene {
  const mesh::TriangleMesh& mesh;
  std::vector<Eigen::Vector3d> normals;  // unit vertex normals (Gouraud only)
};

bool same_surface_options(const RenderOptions& o, const RenderOptions& first) {
  return o.width == first.width && o.height == first.height && o.background == first.background &&
         o.margin_fraction == first.margin_fraction && o.flat_shading == first.flat_shading &&
         o.ambient == first.ambient && o.supersample == first.supersample &&
         o.cull_back_faces == first.cull_back_faces;
}

std::vector<Eigen::Vector3d> vertex_normals(const mesh::TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> normals(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    const Eigen::Vector3d n = (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a);  // area-weighted
    for (const int v : f) normals[v] += n;
  }
  for (auto& n : normals) {
    const double len = n.norm();
    n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return normals;
}

Rgb majority(Rgb a, Rgb b, Rgb c) {
  if (a == b || a == c) return a;
  if (b == c) return b;
  return a;
}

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

// Edge a->b owns its pixels exactly on the line when this holds; P(d) xor P(-d) for every d != 0,
// so two triangles sharing an edge never both draw (or both skip) a sample on it.
bool owns_boundary(std::int64_t dx, std::int64_t dy) { return dy > 0 || (dy == 0 && dx < 0); }

// A face in screen space, its vertices ordered so that the edge functions are >= 0 inside.
struct ScreenFace {
  std::array<int, 3> idx;
  const ScreenVertex* v[3];
  std::int64_t area;  // twice the signed area in fixed point; 0: degenerate
  bool back_facing;
};

ScreenFace screen_face(const ScreenVertices& sv, const std::array<int, 3>& face) {
  ScreenFace s{face, {&sv[face[0]], &sv[face[1]], &sv[face[2]]}, 0, false};
  const ScreenVertex *v0 = s.v[0], *v1 = s.v[1], *v2 = s.v[2];
  s.area = (v1->x - v0->x) * (v2->y - v0->y) - (v1->y - v0->y) * (v2->x - v0->x);
  // With y down, faces that are counter-clockwise seen from the camera have negative area.
  s.back_facing = s.area > 0;
  if (s.area < 0) {
    std::swap(s.v[1], s.v[2]);
    std::swap(s.idx[1], s.idx[2]);
    s.area = -s.area;
  }
  return s;
}

// Edge function E_ab(p) = (b-a) x (p-a) of edge e (opposite vertex e) at the centre of sample (i, j).
std::int64_t edge_at(const ScreenFace& s, int e, std::int64_t i, std::int64_t j) {
  const ScreenVertex* a = s.v[(e + 1) % 3];
  const ScreenVertex* b = s.v[(e + 2) % 3];
  const std::int64_t px = i * kSubpixel + kHalfSample;
  const std::int64_t py = j * kSubpixel + kHalfSample;
  return (b->x - a->x) * (py - a->y) - (b->y - a->y) * (px - a->x);
}

// Fills `sv` (its buffer is reused from view to view).
void project_vertices(const mesh::TriangleMesh& mesh, const Projection& proj, const RenderOptions& o,
                      ScreenVertices& sv) {
  const double s = proj.pixels_per_mm * o.supersample;
  const double cx = 0.5 * o.width * o.supersample;
  const double cy = 0.5 * o.height * o.supersample;
  sv.resize(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d d = mesh.vertices[i] - proj.centre;
    const double x = cx + s * d.dot(proj.right);
    const double y = cy - s * d.dot(proj.up);
    sv[i].x = std::llround(x * kSubpixel);
    sv[i].y = std::llround(y * kSubpixel);
    sv[i].z = d.dot(proj.forward);
  }
}

// Fills `cov` from the vertices `sv` projected in its view.
void rasterise_surface(const mesh::TriangleMesh& mesh, const ScreenVertices& sv, const RenderOptions& o,
                       Coverage& cov) {
  cov.w = o.width * o.supersample;
  cov.h = o.height * o.supersample;
  cov.depth.assign(static_cast<std::size_t>(cov.w) * cov.h, std::numeric_limits<float>::infinity());
  cov.face.assign(cov.depth.size(), -1);

  const std::int64_t max_x = cov.w - 1;
  const std::int64_t max_y = cov.h - 1;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const ScreenFace sf = screen_face(sv, mesh.faces[f]);
    if (sf.area == 0) continue;
    if (sf.back_facing && o.cull_back_faces) continue;
    const ScreenVertex *v0 = sf.v[0], *v1 = sf.v[1], *v2 = sf.v[2];
    const std::int64_t lo_x = std::min({v0->x, v1->x, v2->x});
    const std::int64_t hi_x = std::max({v0->x, v1->x, v2->x});
    const std::int64_t lo_y = std::min({v0->y, v1->y, v2->y});
    const std::int64_t hi_y = std::max({v0->y, v1->y, v2->y});
    // Samples i with centre i*kSubpixel + kHalfSample inside [lo, hi].
    const std::int64_t i0 =
        std::max<std::int64_t>(0, floor_div(lo_x - kHalfSample + kSubpixel - 1, kSubpixel));
    const std::int64_t i1 = std::min<std::int64_t>(max_x, floor_div(hi_x - kHalfSample, kSubpixel));
    const std::int64_t j0 =
        std::max<std::int64_t>(0, floor_div(lo_y - kHalfSample + kSubpixel - 1, kSubpixel));
    const std::int64_t j1 = std::min<std::int64_t>(max_y, floor_div(hi_y - kHalfSample, kSubpixel));
    if (i0 > i1 || j0 > j1) continue;

    // Edge functions, w0 opposite v0 etc., all >= 0 inside, stepped across the bounding box.
    std::int64_t row[3], step_x[3], step_y[3], bias[3];
    for (int e = 0; e < 3; ++e) {
      const std::int64_t dx = sf.v[(e + 2) % 3]->x - sf.v[(e + 1) % 3]->x;
      const std::int64_t dy = sf.v[(e + 2) % 3]->y - sf.v[(e + 1) % 3]->y;
      row[e] = edge_at(sf, e, i0, j0);
      step_x[e] = -dy * kSubpixel;
      step_y[e] = dx * kSubpixel;
      bias[e] = owns_boundary(dx, dy) ? 0 : -1;
    }
    const double inv_area = 1.0 / static_cast<double>(sf.area);
    const double z0 = v0->z, z1 = v1->z, z2 = v2->z;
    for (std::int64_t j = j0; j <= j1; ++j) {
      std::int64_t w0 = row[0], w1 = row[1], w2 = row[2];
      const std::size_t line = static_cast<std::size_t>(j) * cov.w;
      for (std::int64_t i = i0; i <= i1; ++i) {
        if ((w0 + bias[0]) >= 0 && (w1 + bias[1]) >= 0 && (w2 + bias[2]) >= 0) {
          const double b0 = static_cast<double>(w0) * inv_area;
          const double b1 = static_cast<double>(w1) * inv_area;
          const double b2 = static_cast<double>(w2) * inv_area;
          const float z = static_cast<float>(b0 * z0 + b1 * z1 + b2 * z2);
          const std::size_t at = line + static_cast<std::size_t>(i);
          if (z < cov.depth[at]) {
            cov.depth[at] = z;
            cov.face[at] = static_cast<int>(f);
          }
        }
        w0 += step_x[0];
        w1 += step_x[1];
        w2 += step_x[2];
      }
      row[0] += step_y[0];
      row[1] += step_y[1];
      row[2] += step_y[2];
    }
  }
}

// Colours every covered sample from the face seen there: Gouraud (lit vertex colours,
// barycentric weights from the same edge functions as the rasteriser) or flat.
void shade_surface(const Scene& scene, const std::vector<Rgb>& colours, const Coverage& cov,
                   const ScreenVertices& sv, const Projection& proj, const RenderOptions& o, Frame& frame) {
  const mesh::TriangleMesh& mesh = scene.mesh;
  const Eigen::Vector3d towards_camera = -proj.forward;
  // Gouraud: lit colour per vertex (headlight: the light comes from the camera).
  std::vector<std::array<float, 3>> lit;
  if (!o.flat_shading) {
    lit.resize(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      double lambert = scene.normals[i].dot(towards_camera);
      lambert = o.cull_back_faces ? std::max(0.0, lambert) : std::abs(lambert);
      const double intensity = o.ambient + (1 - o.ambient) * lambert;
      const Rgb c = colours[i];
      lit[i] = {static_cast<float>(c.r * intensity), static_cast<float>(c.g * intensity),
                static_cast<float>(c.b * intensity)};
    }
  }
  int last = -1;  // neighbouring samples mostly see the same face: its set-up is kept
  ScreenFace sf{};
  double inv_area = 0;
  for (int j = 0; j < cov.h; ++j) {
    for (int i = 0; i < cov.w; ++i) {
      const std::size_t at = static_cast<std::size_t>(j) * cov.w + i;
      const int f = cov.face[at];
      if (f < 0) continue;
      if (f != last) {
        sf = screen_face(sv, mesh.faces[f]);
        inv_area = 1.0 / static_cast<double>(sf.area);
        last = f;
      }
      std::uint8_t* p = &frame.rgb[at * 3];
      if (o.flat_shading) {
        const Eigen::Vector3d n = mesh::face_normal(mesh, f).normalized();
        const double lambert = std::abs(n.dot(towards_camera));  // sign known: front, or two-sided
        const double intensity = o.ambient + (1 - o.ambient) * lambert;
        const Rgb c = majority(colours[sf.idx[0]], colours[sf.idx[1]], colours[sf.idx[2]]);
        const float face_rgb[3] = {static_cast<float>(c.r * intensity), static_cast<float>(c.g * intensity),
                                   static_cast<float>(c.b * intensity)};
        for (int k = 0; k < 3; ++k) p[k] = to_byte(face_rgb[k]);
      } else {
        const double b0 = static_cast<double>(edge_at(sf, 0, i, j)) * inv_area;
        const double b1 = static_cast<double>(edge_at(sf, 1, i, j)) * inv_area;
        const double b2 = static_cast<double>(edge_at(sf, 2, i, j)) * inv_area;
        const auto& c0 = lit[sf.idx[0]];
        const auto& c1 = lit[sf.idx[1]];
        const auto& c2 = lit[sf.idx[2]];
        for (int k = 0; k < 3; ++k) p[k] = to_byte(b0 * c0[k] + b1 * c1[k] + b2 * c2[k]);
      }
    }
  }
}

struct GraphPoint {
  double x = 0;  // sample units
  double y = 0;
  double z = 0;  // mm along forward
};

GraphPoint to_samples(const Projection& proj, int k, const Eigen::Vector3d& p) {
  const Eigen::Vector2d px = proj.to_pixel(p);
  return {px.x() * k, px.y() * k, proj.depth(p)};
}

bool unoccluded(const Frame& frame, const RenderOptions& o, int i, int j, double z) {
  if (o.graph_through_surface) return true;
  const float surface = (*frame.depth)[static_cast<std::size_t>(j) * frame.w + i];
  return z <= static_cast<double>(surface) + o.occlusion_tolerance_mm;
}

// Thick segment as a capsule (all samples within half_width of the segment), row by row.
void draw_edge(Frame& frame, const RenderOptions& o, const GraphPoint& a, const GraphPoint& b, double hw) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  const int j0 = std::max(0, static_cast<int>(std::floor(std::min(a.y, b.y) - hw)));
  const int j1 = std::min(frame.h - 1, static_cast<int>(std::floor(std::max(a.y, b.y) + hw)));
  for (int j = j0; j <= j1; ++j) {
    const double py = j + 0.5;
    double t_lo = 0, t_hi = 1;  // segment part within hw of this row in y
    if (dy != 0) {
      t_lo = (py - hw - a.y) / dy;
      t_hi = (py + hw - a.y) / dy;
      if (t_lo > t_hi) std::swap(t_lo, t_hi);
      t_lo = std::max(0.0, t_lo);
      t_hi = std::min(1.0, t_hi);
      if (t_lo > t_hi) continue;
    } else if (std::abs(py - a.y) > hw) {
      continue;
    }
    const double xa = a.x + t_lo * dx, xb = a.x + t_hi * dx;
    const int i0 = std::max(0, static_cast<int>(std::floor(std::min(xa, xb) - hw)));
    const int i1 = std::min(frame.w - 1, static_cast<int>(std::floor(std::max(xa, xb) + hw)));
    for (int i = i0; i <= i1; ++i) {
      const double px = i + 0.5;
      double t = len2 > 0 ? ((px - a.x) * dx + (py - a.y) * dy) / len2 : 0.0;
      t = std::clamp(t, 0.0, 1.0);
      const double ex = px - (a.x + t * dx), ey = py - (a.y + t * dy);
      if (ex * ex + ey * ey > hw * hw) continue;
      const double z = a.z + t * (b.z - a.z);
      const double alpha = unoccluded(frame, o, i, j, z) ? 1.0 : o.occluded_graph_opacity;
      if (alpha > 0) frame.blend(i, j, o.edge_colour, alpha);
    }
  }
}

void draw_node(Frame& frame, const RenderOptions& o, const GraphPoint& c, double radius, double outline,
               Rgb fill, double alpha) {
  const int j0 = std::max(0, static_cast<int>(std::floor(c.y - radius)));
  const int j1 = std::min(frame.h - 1, static_cast<int>(std::floor(c.y + radius)));
  const int i0 = std::max(0, static_cast<int>(std::floor(c.x - radius)));
  const int i1 = std::min(frame.w - 1, static_cast<int>(std::floor(c.x + radius)));
  const double r2 = radius * radius;
  const double inner = std::max(0.0, radius - outline);
  const double inner2 = inner * inner;
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const double ex = i + 0.5 - c.x, ey = j + 0.5 - c.y;
      const double d2 = ex * ex + ey * ey;
      if (d2 > r2) continue;
      frame.blend(i, j, (outline > 0 && d2 > inner2) ? o.node_outline_colour : fill, alpha);
    }
  }
}

void draw_graph(const GraphOverlay& g, const Projection& proj, const RenderOptions& o, Frame& frame) {
  const int k = o.supersample;
  std::vector<GraphPoint> pts(g.nodes.size());
  for (std::size_t n = 0; n < g.nodes.size(); ++n) pts[n] = to_samples(proj, k, g.nodes[n]);
  const double hw = 0.5 * o.edge_width_px * k;
  if (hw > 0) {
    for (const auto& [ea, eb] : g.edges) draw_edge(frame, o, pts[ea], pts[eb], hw);
  }
  for (std::size_t n = 0; n < pts.size(); ++n) {
    const GraphPoint& c = pts[n];
    const double radius = (g.node_radius_px.empty() ? o.node_radius_px : g.node_radius_px[n]) * k;
    if (radius <= 0) continue;
    // A node is occluded as a whole, judged at the sample under its centre.
    const int ci = static_cast<int>(std::floor(c.x));
    const int cj = static_cast<int>(std::floor(c.y));
    const bool inside = ci >= 0 && cj >= 0 && ci < frame.w && cj < frame.h;
    const double alpha = (!inside || unoccluded(frame, o, ci, cj, c.z)) ? 1.0 : o.occluded_graph_opacity;
    if (alpha <= 0) continue;
    const Rgb fill = g.node_colours.empty() ? o.node_colour : g.node_colours[n];
    draw_node(frame, o, c, radius, o.node_outline_px * k, fill, alpha);
  }
}

// Box filter k x k samples into the output at column offset x_offset.
void downsample(const Frame& frame, int k, RgbImage& out, int x_offset) {
  const int w = frame.w / k;
  const int h = frame.h / k;
  const int n = k * k;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int sum[3] = {0, 0, 0};
      for (int sy = 0; sy < k; ++sy) {
        const std::uint8_t* p = &frame.rgb[(static_cast<std::size_t>(y * k + sy) * frame.w + x * k) * 3];
        for (int sx = 0; sx < k; ++sx, p += 3) {
          sum[0] += p[0];
          sum[1] += p[1];
          sum[2] += p[2];
        }
      }
      const std::size_t at = (static_cast<std::size_t>(y) * out.width + x_offset + x) * 3;
      for (int c = 0; c < 3; ++c) out.pixels[at + c] = static_cast<std::uint8_t>((sum[c] + n / 2) / n);
    }
  }
}

// Greedy max-min palette over a 16-level RGB grid with the integer "redmean" distance (exactly
// reproducible: no floating point), avoiding greys, very dark and very light colours.
std::vector<Rgb> build_palette() {
  constexpr int kColours = 128;
  std::vector<Rgb> candidates;
  for (int r = 0; r < 16; ++r) {
    for (int g = 0; g < 16; ++g) {
      for (int b = 0; b < 16; ++b) {
        const int R = r * 17, G = g * 17, B = b * 17;
        const int luma = (299 * R + 587 * G + 114 * B) / 1000;
        const int chroma = std::max({R, G, B}) - std::min({R, G, B});
        if (luma < 45 || luma > 225 || chroma < 60) continue;
        candidates.push_back(
            {static_cast<std::uint8_t>(R), static_cast<std::uint8_t>(G), static_cast<std::uint8_t>(B)});
      }
    }
  }
  const auto distance = [](Rgb p, Rgb q) -> std::int64_t {
    const std::int64_t rm = (p.r + q.r) / 2;
    const std::int64_t dr = p.r - q.r, dg = p.g - q.g, db = p.b - q.b;
    return (512 + rm) * dr * dr + 1024 * dg * dg + (767 - rm) * db * db;
  };
  std::vector<std::int64_t> nearest(candidates.size(), std::numeric_limits<std::int64_t>::max());
  const auto take = [&](Rgb c) {
    for (std::size_t i = 0; i < candidates.size(); ++i)
      nearest[i] = std::min(nearest[i], distance(c, candidates[i]));
  };
  for (const Rgb avoid : {Rgb{255, 255, 255}, Rgb{0, 0, 0}, kUnlabelled, Rgb{128, 128, 128}}) take(avoid);
  std::vector<Rgb> palette;
  for (int n = 0; n < kColours; ++n) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < candidates.size(); ++i) {
      if (nearest[i] > nearest[best]) best = i;  // ties: lowest index
    }
    palette.push_back(candidates[best]);
    take(candidates[best]);
  }
  return palette;
}

}  // namespace

Rgb lerp(Rgb a, Rgb b, double t) {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  return {to_byte(a.r + t * (b.r - a.r)), to_byte(a.g + t * (b.g - a.g)), to_byte(a.b + t * (b.b - a.b))};
}

Rgb label_colour(int label) {
  if (label == 0) return kUnlabelled;
  if (label < 0) return {128, 128, 128};
  static const std::vector<Rgb> palette = build_palette();
  return palette[static_cast<std::size_t>(label - 1) % palette.size()];
}

const char* view_name(View view) {
  switch (view) {
    case View::kLeft:
      return "left";
    case View::kRight:
      return "right";
    case View::kTop:
      return "top";
    case View::kBottom:
      return "bottom";
    case View::kFront:
      return "front";
    case View::kBack:
      return "back";
  }
  return "unknown";
}

void GraphOverlay::validate() const {
  const std::size_t n = nodes.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!nodes[i].allFinite())
      throw InvalidInputError("GraphOverlay: node " + std::to_string(i) + " is not finite");
  }
  if (!node_colours.empty() && node_colours.size() != n) {
    throw InvalidInputError("GraphOverlay: node_colours must be empty or have one entry per node");
  }
  if (!node_radius_px.empty() && node_radius_px.size() != n) {
    throw InvalidInputError("GraphOverlay: node_radius_px must be empty or have one entry per node");
  }
  for (const double r : node_radius_px) {
    if (!(r >= 0 && finite(r)))
      throw InvalidInputError("GraphOverlay: node_radius_px must be finite and >= 0");
  }
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const auto [a, b] = edges[e];
    if (a < 0 || b < 0 || static_cast<std::size_t>(a) >= n || static_cast<std::size_t>(b) >= n) {
      throw InvalidInputError("GraphOverlay: edge " + std::to_string(e) + " refers to a node outside 0.." +
                              std::to_string(static_cast<long long>(n) - 1));
    }
  }
}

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

Eigen::Vector2d Projection::to_pixel(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - centre;
  return {0.5 * width + pixels_per_mm * d.dot(right), 0.5 * height - pixels_per_mm * d.dot(up)};
}

double Projection::depth(const Eigen::Vector3d& p) const { return (p - centre).dot(forward); }

Projection fit_projection(const mesh::TriangleMesh& mesh, const std::vector<View>& views, View view,
                          const RenderOptions& options) {
  options.validate();
  return fit(bounding_box(mesh.vertices), views.empty() ? std::vector<View>{view} : views, view, options);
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
    colours.push_back(p.colours.empty() ? std::vector<Rgb>(mesh.vertices.size(), kUnlabelled) : p.colours);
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

}  // namespace brainmatch::render
