// The orthographic camera: view frames, the common scale that fits a box in every view.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "detail.h"

namespace brainmatch::render {
namespace detail {
namespace {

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

}  // namespace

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

}  // namespace detail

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

Eigen::Vector2d Projection::to_pixel(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - centre;
  return {0.5 * width + pixels_per_mm * d.dot(right), 0.5 * height - pixels_per_mm * d.dot(up)};
}

double Projection::depth(const Eigen::Vector3d& p) const { return (p - centre).dot(forward); }

Projection fit_projection(const mesh::TriangleMesh& mesh, const std::vector<View>& views, View view,
                          const RenderOptions& options) {
  options.validate();
  return detail::fit(detail::bounding_box(mesh.vertices), views.empty() ? std::vector<View>{view} : views,
                     view, options);
}

}  // namespace brainmatch::render
