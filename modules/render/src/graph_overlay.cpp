// The graph overlay: its checks, and edges as capsules and nodes as discs drawn over the
// surface, occluded by its depth buffer.
#include <algorithm>
#include <cmath>
#include <string>

#include "brainmatch/core/error.h"
#include "detail.h"

namespace brainmatch::render {
namespace detail {
namespace {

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

}  // namespace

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

}  // namespace detail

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
    if (!(r >= 0 && std::isfinite(r)))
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

}  // namespace brainmatch::render
