// The surface in one view: vertices to fixed-point screen space, the z-buffered coverage
// (nearest face per sample, edge functions with a tie rule), shading and the box filter.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "detail.h"

namespace brainmatch::render::detail {
namespace {

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

Rgb majority(Rgb a, Rgb b, Rgb c) {
  if (a == b || a == c) return a;
  if (b == c) return b;
  return a;
}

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

}  // namespace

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
        for (int k = 0; k < 3; ++k) p[k] = colour_channel(face_rgb[k]);
      } else {
        const double b0 = static_cast<double>(edge_at(sf, 0, i, j)) * inv_area;
        const double b1 = static_cast<double>(edge_at(sf, 1, i, j)) * inv_area;
        const double b2 = static_cast<double>(edge_at(sf, 2, i, j)) * inv_area;
        const auto& c0 = lit[sf.idx[0]];
        const auto& c1 = lit[sf.idx[1]];
        const auto& c2 = lit[sf.idx[2]];
        for (int k = 0; k < 3; ++k) p[k] = colour_channel(b0 * c0[k] + b1 * c1[k] + b2 * c2[k]);
      }
    }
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

}  // namespace brainmatch::render::detail
