// The patient-to-atlas recipe: alignment, graph matching coarse to fine, deformation graph.
#include "brainmatch/matching/atlas_map.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "brainmatch/core/error.h"

namespace brainmatch::matching {

AtlasMap map_onto_atlas(const SegmentedLevels& patient, const SegmentedLevels& atlas,
                        const AtlasMapOptions& o, const std::function<void(const char* stage)>& stage,
                        const IntensityPairs* intensity, const AlignmentResult* aligned) {
  const auto& ps = patient.segmentation.levels;
  const auto& as = atlas.segmentation.levels;
  const int levels = static_cast<int>(ps.size());
  if (levels == 0 || as.size() != ps.size() || patient.meshes.size() != ps.size() ||
      atlas.meshes.size() != as.size())
    throw InvalidInputError("map_onto_atlas: patient and atlas need the same number of levels, one mesh each");
  const auto begin = [&stage](const char* name) {
    if (stage) stage(name);
  };
  AtlasMap r;
  begin("align");
  r.alignment =
      aligned != nullptr
          ? *aligned
          : align_surfaces({patient.meshes.back().get().vertices, ps.back().curvature.normals},
                           {atlas.meshes.back().get().vertices, as.back().curvature.normals}, o.alignment);
  const int dense = std::min(o.dense_level, levels - 1);
  r.agreement = surface_agreement({patient.meshes[dense].get().vertices, ps[dense].curvature.normals},
                                  {atlas.meshes[dense].get().vertices, as[dense].curvature.normals},
                                  r.alignment.transform);
  if (r.agreement < o.min_agreement) {
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  "the global alignment onto the atlas failed: it carries only %.0f %% of the surface onto "
                  "the atlas's (a good one: 19-26 %% between different brains, against %.0f %% required)",
                  100 * r.agreement, 100 * o.min_agreement);
    throw AlignmentFailedError(buf);
  }
  begin("match");
  r.levels = match_hierarchy(patient.segmentation, atlas.segmentation, r.alignment.transform, o.match);
  begin("deform");
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> landmarks;
  for (const auto& m : r.levels[0].matches)
    landmarks.emplace_back(ps[0].nodes[m.patient - 1].centroid, as[0].nodes[m.atlas - 1].centroid);
  auto moving = classed_points(patient.meshes[dense], ps[dense].curvature);
  auto fixed = classed_points(atlas.meshes[dense], as[dense].curvature);
  if (o.sulcus_pairs)
    assign_sulcus_groups(ps[dense].sulcus, as[dense].sulcus, r.levels[dense], &moving, &fixed);
  r.map = fit_deformation(moving, fixed, r.levels.back().transform, landmarks, o.deformation, intensity);
  return r;
}

}  // namespace brainmatch::matching
