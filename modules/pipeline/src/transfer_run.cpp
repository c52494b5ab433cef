// The transfer run: the patient segmented (while the atlas loads), then the patient-to-atlas
// map and the labels carried across.
#include <future>
#include <map>
#include <utility>

#include "atlas_files.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/matching/atlas_map.h"
#include "brainmatch/render/slices.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Everything after the patient's segmentation: alignment, matching, map and labels.
void match_and_transfer(const fs::path& patient, const volume::Volume& t1, const Atlas& atlas,
                        const TransferOptions& o, TransferResult* result) {
  TransferResult& r = *result;
  const auto& ps = r.patient.segmentation;
  const int levels = static_cast<int>(ps.levels.size());
  if (levels != static_cast<int>(atlas.segmentation.levels.size())) {
    throw InvalidInputError(atlas.dir.string() + ": the atlas has " +
                            std::to_string(atlas.segmentation.levels.size()) + " levels, the patient " +
                            std::to_string(levels) + "; use the same --levels as the atlas build");
  }
  // A patient that is not a brain (a sphere, noise) has almost no folds to match.
  const std::size_t coarse_sulci = ps.levels.back().nodes.size();
  const std::size_t atlas_sulci = atlas.segmentation.levels.back().nodes.size();
  if (coarse_sulci < std::max<std::size_t>(3, atlas_sulci / 5)) {
    throw InvalidInputError(patient.string() + ": only " + std::to_string(coarse_sulci) +
                            " sulci at the coarsest level against the atlas's " +
                            std::to_string(atlas_sulci) +
                            "; this does not look like a brain T1 (check the image, or --iso)");
  }
  StageTimer timer(o.segment.surface.quiet);
  const auto& pm = r.patient.surface.hierarchy.levels;
  matching::AtlasMapOptions recipe;
  recipe.alignment = o.alignment;
  recipe.alignment.threads = o.segment.surface.threads;
  recipe.match = o.match;
  recipe.deformation = o.deformation;
  recipe.sulcus_pairs = o.sulcus_pairs;
  matching::SegmentedLevels patient_levels{ps, {}};
  for (const auto& l : pm) patient_levels.meshes.emplace_back(l.mesh);
  matching::SegmentedLevels atlas_levels{atlas.segmentation, {atlas.meshes.begin(), atlas.meshes.end()}};
  const bool refuse = o.segment.surface.refuse_unlabelable && !o.segment.surface.force;
  recipe.min_agreement = refuse ? kMinAlignmentAgreement : 0.0;
  bool timing = false;
  matching::AtlasMap mapped;
  try {
    mapped = matching::map_onto_atlas(patient_levels, atlas_levels, recipe, [&timer, &timing](const char* stage) {
      if (timing) timer.end();
      timer.begin(stage);
      timing = true;
    });
  } catch (const matching::AlignmentFailedError& e) {
    throw InvalidInputError(patient.string() + ": " + e.what() +
                            "; check the image's orientation header and that it is a whole brain (--force "
                            "goes on anyway)");
  }
  timer.end();
  r.alignment_agreement = mapped.agreement;
  if (mapped.agreement < kMinAlignmentAgreement) {
    const std::string problem = "the global alignment onto the atlas looks failed (" +
                                std::to_string(static_cast<int>(std::lround(100 * mapped.agreement))) +
                                " % of the surface carried onto the atlas's); the labels are unreliable";
    r.patient.surface.warnings.push_back(problem);
    if (!o.segment.surface.quiet)
      std::fprintf(stderr, "[brainmatch] warning: %s: %s\n", patient.c_str(), problem.c_str());
  }
  r.alignment = std::move(mapped.alignment);
  r.levels = std::move(mapped.levels);
  r.map = std::move(mapped.map);
  timer.begin("transfer");
  // A parcellation of the whole cortex paints the whole ribbon; an atlas that labels only
  // some of it (coverage below one half) also decides how far its labels reach, and keeps
  // the narrow vote that does not erode thin labels.
  r.gated = atlas.ribbon_coverage < 0.5;
  transfer::SurfaceTransferOptions surface = o.surface;
  surface.threads = o.segment.surface.threads;
  if (!r.gated) surface.neighbours = o.surface.parcellation_neighbours;
  r.vertex_labels = transfer::transfer_surface_labels(
      pm[0].mesh, matching::concave_flags(ps.levels[0].curvature), r.map, atlas.meshes[0],
      matching::concave_flags(atlas.segmentation.levels[0].curvature), atlas.vertex_labels, surface);
  transfer::PaintOptions paint = o.paint;
  paint.threads = o.segment.surface.threads;
  paint.ribbon_low =
      0.5 * r.patient.surface.isovalue.pial;  // inside the brain; the atlas gate decides about CSF
  paint.ribbon_high = r.patient.surface.isovalue.white;
  const auto carry = [&r](const Eigen::Vector3d& x) { return r.map.apply(x); };
  r.dseg = r.gated ? transfer::paint_ribbon(t1, pm[0].mesh, r.vertex_labels, paint, carry, &atlas.labels)
                   : transfer::paint_ribbon(t1, pm[0].mesh, r.vertex_labels, paint);
  transfer::paint_volume_labels(t1, paint, carry, atlas.labels, atlas.volume_labels, &r.dseg);
  if (o.segment.pictures) {
    std::map<int, Rgb> colour;
    for (const auto& e : atlas.lut) colour[e.index] = e.rgb;
    r.label_slices = render::render_label_slices(t1, r.dseg, [&colour](int l) {
      const auto it = colour.find(l);
      return it == colour.end() ? Rgb{255, 255, 255} : it->second;
    });
  }
  timer.end();
  r.stage_seconds = timer.stages();
}

}  // namespace

TransferResult run_transfer(const fs::path& patient, const Atlas& atlas, const TransferOptions& o) {
  TransferResult r;
  volume::Volume t1;  // the patient image as read, for the ribbon painting
  r.patient = run_segment(patient, o.segment, &t1);
  match_and_transfer(patient, t1, atlas, o, &r);
  return r;
}

TransferResult run_transfer(const fs::path& patient, const fs::path& atlas_dir, const TransferOptions& o,
                            Atlas* atlas) {
  read_atlas_manifest(atlas_dir);  // a wrong atlas fails before any work
  TransferResult r;
  volume::Volume t1;
  if (worker_count(o.segment.surface.threads) < 2) {
    *atlas = load_atlas(atlas_dir);
    r.patient = run_segment(patient, o.segment, &t1);
  } else {
    auto loading = std::async(std::launch::async, [&atlas_dir] { return load_atlas(atlas_dir); });
    try {
      r.patient = run_segment(patient, o.segment, &t1);
    } catch (...) {
      loading.wait();
      throw;
    }
    *atlas = loading.get();
  }
  match_and_transfer(patient, t1, *atlas, o, &r);
  return r;
}

}  // namespace brainmatch::pipeline
