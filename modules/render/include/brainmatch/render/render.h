#pragma once
//! \file Deterministic headless software rasteriser for quality-control pictures of a surface
//! coloured per vertex, with a graph (nodes and edges, e.g. the sulcus topology graph) drawn
//! over it, like Fig. 13 and Fig. 15 of Vivodtzev et al. 2003. Colours are core's `Rgb`, labels
//! without a colour of their own `label_colour()` (core/colour.h).
#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

#include "brainmatch/core/colour.h"
#include "brainmatch/core/png.h"
#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::render {

//! Where the camera sits, in world RAS. Orthographic; every view keeps a right-handed frame.
enum class View {
  kLeft,    //!< from the patient's left (looks along +x); superior up, anterior on the left
  kRight,   //!< from the patient's right (looks along -x); superior up, anterior on the right
  kTop,     //!< from above (looks along -z); anterior up, patient's right on the right
  kBottom,  //!< from below (looks along +z); anterior up, patient's right on the left
  kFront,   //!< from the front (looks along -y); superior up, patient's right on the left
  kBack,    //!< from behind (looks along +y); superior up, patient's right on the right
};

//! "left", "right", "top", "bottom", "front", "back".
const char* view_name(View view);

//! A graph drawn over the surface: nodes in world RAS mm, edges as node index pairs.
struct GraphOverlay {
  std::vector<Eigen::Vector3d> nodes;
  std::vector<Rgb> node_colours;           //!< empty (RenderOptions::node_colour) or one per node
  std::vector<double> node_radius_px;      //!< empty (RenderOptions::node_radius_px) or one per node
  std::vector<std::pair<int, int>> edges;  //!< indices into `nodes`

  //! Throws InvalidInputError naming the bad field (sizes, indices, non-finite values).
  void validate() const;
};

//! Picture settings. Sizes in pixels are output pixels (before supersampling).
struct RenderOptions {
  int width = 800;   //!< per view
  int height = 600;  //!< per view
  Rgb background{255, 255, 255};
  double margin_fraction = 0.04;  //!< empty border on every side, fraction of min(width, height)
  bool flat_shading = false;      //!< one colour per face (majority of its vertices) and face normal
  double ambient = 0.35;          //!< intensity = ambient + (1 - ambient) max(0, n . towards_camera)
  int supersample = 2;            //!< k: render at k x k samples per pixel, box-filter down
  bool cull_back_faces = true;    //!< right for closed meshes; false draws both sides (two-sided light)

  Rgb node_colour{255, 255, 255};
  Rgb node_outline_colour{0, 0, 0};
  double node_radius_px = 5;
  double node_outline_px = 1;
  Rgb edge_colour{0, 0, 0};
  double edge_width_px = 2;
  //! When false, a graph element is occluded when it lies more than occlusion_tolerance_mm
  //! behind the first surface hit of its pixel: a node as a whole (tested at its centre), an
  //! edge per pixel. Occluded parts are blended at occluded_graph_opacity (0: not drawn).
  bool graph_through_surface = false;
  double occlusion_tolerance_mm = 2.0;
  double occluded_graph_opacity = 0.0;

  //! Throws InvalidInputError naming the bad field.
  void validate() const;
};

//! The orthographic camera of one view: output pixel (x right, y down, pixel centres at .5) of
//! a world point is (width/2 + s (p-c).right, height/2 - s (p-c).up); depth is (p-c).forward mm.
struct Projection {
  Eigen::Vector3d right, up, forward;  //!< unit vectors in world RAS
  Eigen::Vector3d centre;              //!< world point at the picture centre (bounding-box centre)
  double pixels_per_mm = 1;            //!< output pixels per mm, the same for all views of one call
  int width = 0;
  int height = 0;

  Eigen::Vector2d to_pixel(const Eigen::Vector3d& p) const;
  double depth(const Eigen::Vector3d& p) const;  //!< smaller is nearer the camera
};

//! The camera render_views() uses for `view` when called with `views` (the scale fits the
//! mesh's bounding box in every one of them; `view` need not be among them).
Projection fit_projection(const mesh::TriangleMesh& mesh, const std::vector<View>& views, View view,
                          const RenderOptions& options = {});

//! Renders one view: z-buffered, Lambert + ambient with a headlight, Gouraud-interpolated vertex
//! colours (or flat), then the graph. `vertex_colours` is empty (all label_colour(0)) or one per
//! vertex. Same inputs, same bytes. Throws InvalidInputError on bad options, colours or faces.
RgbImage render_view(const mesh::TriangleMesh& mesh, const std::vector<Rgb>& vertex_colours, View view,
                     const RenderOptions& options = {}, const GraphOverlay* graph = nullptr);

//! The views side by side (left to right, in order), at one common scale; the picture is
//! (views.size() * width) x height.
RgbImage render_views(const mesh::TriangleMesh& mesh, const std::vector<Rgb>& vertex_colours,
                      const std::vector<View>& views, const RenderOptions& options = {},
                      const GraphOverlay* graph = nullptr);

//! One of several pictures render_pictures() draws of the same mesh and views.
struct Picture {
  std::vector<Rgb> colours;             //!< empty (all label_colour(0)) or one per vertex
  RenderOptions options;                //!< the surface fields must be the same for every picture
  const GraphOverlay* graph = nullptr;  //!< drawn over this picture only
};

//! Several pictures of one mesh from the same views that differ only in the vertex colours, the
//! graph and the graph settings: each view is rasterised once (depth and visible face per
//! sample) and shaded per picture. Picture p is byte-identical to render_views(mesh,
//! pictures[p].colours, views, pictures[p].options, pictures[p].graph). Throws
//! InvalidInputError when the pictures' surface options (size, background, margin, shading,
//! ambient, supersample, back-face culling) differ.
std::vector<RgbImage> render_pictures(const mesh::TriangleMesh& mesh, const std::vector<View>& views,
                                      const std::vector<Picture>& pictures);

//! A mesh rasterised once from some views (nearest depth and visible face per sample, per
//! view) with the surface options of `options` (size, background, margin, shading, ambient,
//! supersample, back-face culling): what render_pictures() shares among its pictures, kept
//! so that pictures coloured later (say, once a segmentation is known) need not rasterise
//! the surface again. It refers to `mesh`, which must outlive it unchanged. Throws
//! InvalidInputError on bad options, vertices or faces.
class Rasterisation {
 public:
  Rasterisation(const mesh::TriangleMesh& mesh, std::vector<View> views, const RenderOptions& options);
  ~Rasterisation();
  Rasterisation(Rasterisation&&) noexcept;
  Rasterisation& operator=(Rasterisation&&) noexcept;
  Rasterisation(const Rasterisation&) = delete;
  Rasterisation& operator=(const Rasterisation&) = delete;

  //! Pictures of the rasterised surface, each byte-identical to render_views(mesh,
  //! pictures[p].colours, views, pictures[p].options, pictures[p].graph). Throws
  //! InvalidInputError when a picture's surface options differ from the rasterisation's.
  std::vector<RgbImage> render(const std::vector<Picture>& pictures) const;

 private:
  struct Data;
  std::unique_ptr<Data> data_;
};

//! Pictures side by side, top-aligned; shorter ones padded with white.
RgbImage hstack(const std::vector<RgbImage>& images);

//! Pictures one above the other, left-aligned; narrower ones padded with white.
RgbImage vstack(const std::vector<RgbImage>& images);

}  // namespace brainmatch::render
