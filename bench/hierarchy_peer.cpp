// brainmatch's hierarchy against OpenMesh's Decimater with an equivalent custom module
// (edge-length priority, collapse to the midpoint, the same 60-degree normal check; the
// Decimater adds OpenMesh's own link-condition checks), on the same surface and targets.
// Usage: bench_hierarchy SURFACE.surf.gii [repeats]
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "brainmatch/hierarchy/hierarchy.h"
#include "brainmatch/mesh/gifti.h"

namespace {

struct Traits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge | OpenMesh::Attributes::Status);
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

template <class MeshT>
class ModMidpointLength : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModMidpointLength, MeshT, MidpointLength);
  explicit ModMidpointLength(MeshT& m) : Base(m, false), mesh_(m) {}
  float collapse_priority(const CollapseInfo& ci) override {
    const auto p = 0.5 * (ci.p0 + ci.p1);
    for (const auto vh : {ci.v0, ci.v1}) {
      for (auto vf = mesh_.cvf_iter(vh); vf.is_valid(); ++vf) {
        if (*vf == ci.fl || *vf == ci.fr) continue;
        OpenMesh::Vec3d q[3], r[3];
        int k = 0;
        for (auto fv = mesh_.cfv_iter(*vf); fv.is_valid(); ++fv, ++k) {
          q[k] = mesh_.point(*fv);
          r[k] = (*fv == ci.v0 || *fv == ci.v1) ? p : q[k];
        }
        const auto before = (q[1] - q[0]) % (q[2] - q[0]);
        const auto after = (r[1] - r[0]) % (r[2] - r[0]);
        if ((before | after) < 0.5 * before.norm() * after.norm()) return Base::ILLEGAL_COLLAPSE;
      }
    }
    return static_cast<float>((ci.p1 - ci.p0).sqrnorm());
  }
  void preprocess_collapse(const CollapseInfo& ci) override { mesh_.set_point(ci.v1, 0.5 * (ci.p0 + ci.p1)); }

 private:
  MeshT& mesh_;
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_hierarchy SURFACE.surf.gii [repeats]\n");
    return 2;
  }
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const auto input = brainmatch::mesh::gifti_to_surface(brainmatch::mesh::read_gifti(argv[1]), argv[1]);
  const std::vector<double> fractions{1.0, 0.5, 0.2, 0.08};
  std::vector<double> ours, peer;
  std::vector<int> our_counts, peer_counts;
  for (int r = 0; r < repeats; ++r) {
    auto t = std::chrono::steady_clock::now();
    const auto h = brainmatch::hierarchy::build_hierarchy(input);
    ours.push_back(seconds_since(t));
    our_counts.clear();
    for (const auto& l : h.levels) our_counts.push_back(l.mesh.vertex_count());

    t = std::chrono::steady_clock::now();
    OMesh m;
    m.reserve(input.vertices.size(), input.faces.size() * 3 / 2, input.faces.size());
    for (const auto& v : input.vertices) m.add_vertex(OMesh::Point(v[0], v[1], v[2]));
    for (const auto& f : input.faces) {
      m.add_face(m.vertex_handle(static_cast<unsigned>(f[0])), m.vertex_handle(static_cast<unsigned>(f[1])),
                 m.vertex_handle(static_cast<unsigned>(f[2])));
    }
    OpenMesh::Decimater::DecimaterT<OMesh> dec(m);
    typename ModMidpointLength<OMesh>::Handle mod;
    dec.add(mod);
    dec.initialize();
    peer_counts.clear();
    // decimate_to() counts deleted vertices too, so successive levels ask for a number of
    // collapses instead.
    long live = static_cast<long>(input.vertices.size());
    for (double f : fractions) {
      const long target = std::lround(f * static_cast<double>(input.vertices.size()));
      if (live > target) live -= static_cast<long>(dec.decimate(static_cast<size_t>(live - target)));
      peer_counts.push_back(static_cast<int>(live));
    }
    peer.push_back(seconds_since(t));
  }
  std::printf("hierarchy of %d vertices to 100/50/20/8 %%, median of %d runs\n", input.vertex_count(),
              repeats);
  std::printf("  brainmatch (own engine, bucketed length queue): %.3f s, levels", median(ours));
  for (int c : our_counts) std::printf(" %d", c);
  std::printf("\n  OpenMesh Decimater + midpoint length module:    %.3f s, levels", median(peer));
  for (int c : peer_counts) std::printf(" %d", c);
  std::printf("\n  ratio OpenMesh / brainmatch: %.2fx\n", median(peer) / median(ours));
  return 0;
}
