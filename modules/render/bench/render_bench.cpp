// Times render_views({left, top}) at 800 x 600 with 2 x 2 supersampling on a ~400k-vertex,
// ~800k-face surface: a bumpy ellipsoid, or the GIFTI surface given on the command line.
// Usage: bench_render [SURFACE.surf.gii] [repeats]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "brainmatch/mesh/gifti.h"
#include "brainmatch/render/render.h"

namespace {

brainmatch::mesh::TriangleMesh bumpy_ellipsoid(int rings, int segments) {
  const double pi = std::acos(-1.0);
  brainmatch::mesh::TriangleMesh m;
  m.vertices.push_back({0, 0, -60});
  for (int i = 1; i < rings; ++i) {
    const double theta = pi * i / rings;  // from the bottom pole
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * pi * j / segments;
      const double r = 1 + 0.04 * std::sin(23 * theta) * std::sin(19 * phi);
      m.vertices.push_back({70 * r * std::sin(theta) * std::cos(phi),
                            85 * r * std::sin(theta) * std::sin(phi), -60 * r * std::cos(theta)});
    }
  }
  m.vertices.push_back({0, 0, 60});
  const int top = m.vertex_count() - 1;
  const auto id = [&](int ring, int j) { return 1 + (ring - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) m.faces.push_back({0, id(1, j + 1), id(1, j)});
  for (int i = 1; i < rings - 1; ++i) {
    for (int j = 0; j < segments; ++j) {
      m.faces.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  }
  for (int j = 0; j < segments; ++j) m.faces.push_back({top, id(rings - 1, j), id(rings - 1, j + 1)});
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  using brainmatch::render::View;
  const brainmatch::mesh::TriangleMesh mesh =
      argc > 1 ? brainmatch::mesh::gifti_to_surface(brainmatch::mesh::read_gifti(argv[1]), argv[1])
               : bumpy_ellipsoid(448, 894);
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 5;
  std::vector<brainmatch::Rgb> colours;
  for (const auto& v : mesh.vertices)
    colours.push_back(brainmatch::label_colour(1 + static_cast<int>(std::abs(v.y()) / 10)));
  brainmatch::render::GraphOverlay graph;
  for (int i = 0; i < 40; ++i)
    graph.nodes.push_back(mesh.vertices[static_cast<std::size_t>(i) * mesh.vertices.size() / 40]);
  for (int i = 0; i + 1 < 40; ++i) graph.edges.push_back({i, i + 1});

  std::printf("mesh: %d vertices, %d faces; 2 views 800x600, supersample 2, %d repeats\n",
              mesh.vertex_count(), mesh.face_count(), repeats);
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto image = brainmatch::render::render_views(mesh, colours, {View::kLeft, View::kTop}, {}, &graph);
    const auto t1 = std::chrono::steady_clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    if (r == 0) brainmatch::write_png("/tmp/bench_render.png", image);
  }
  std::sort(ms.begin(), ms.end());
  std::printf("render_views: min %.1f ms, median %.1f ms, max %.1f ms\n", ms.front(), ms[ms.size() / 2],
              ms.back());
  return 0;
}
