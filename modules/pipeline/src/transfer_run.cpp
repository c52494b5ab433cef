// The transfer run: the patient segmented (while the atlases load), then each atlas's
// patient-to-atlas map and vote, their fusion and the labels painted on the patient's grid.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>

#include "atlas_files.h"
#include "brainmatch/brainmask/brainmask.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/input_file.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/curvature/curvature.h"
#include "brainmatch/matching/atlas_map.h"
#include "brainmatch/render/slices.h"
#include "brainmatch/render/text.h"
#include "brainmatch/volume/sample.h"
#include "brainmatch/volume/smooth.h"
#include "segment_outputs.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// One atlas's alignment, found beside the patient's segmentation: it needs only the coarsest
// level and its normals. A failure is kept for map_one_atlas, which first checks that the
// patient looks like a brain.
struct EarlyAlignment {
  matching::AlignmentResult alignment;
  bool found = false;  // false with no error: not tried (map_onto_atlas aligns, or refuses the atlas)
  std::exception_ptr error;
};

// qc/labels-slices.png: the labels over five slices per axis of the T1 with the legend of the
// labels present; with several atlases also qc/confidence-slices.png, the fused vote's
// confidence in ten steps over the same slices.
void draw_label_pictures(const volume::Volume& t1, const std::vector<LutEntry>& lut, std::size_t atlases,
                         TransferResult* r) {
  std::map<int, Rgb> colour;
  for (const auto& e : lut) colour[e.index] = e.rgb;
  std::set<int> present;
  for (float v : r->dseg.voxels)
    if (v != 0.0f) present.insert(static_cast<int>(std::lround(v)));
  std::vector<render::LegendEntry> legend;
  for (const auto& e : lut)
    if (present.count(e.index)) legend.push_back({e.rgb, std::to_string(e.index) + " " + e.name});
  const std::string& subject = r->patient.surface.subject;
  const RgbImage labels = render::render_label_mosaic(t1, r->dseg, [&colour](int l) {
    const auto it = colour.find(l);
    return it == colour.end() ? Rgb{255, 255, 255} : it->second;
  });
  r->label_slices = render::with_header(labels, subject + ": transferred labels",
                                        std::to_string(present.size()) +
                                            " labels over the T1, five slices per axis (neurological: patient right "
                                            "on the right)",
                                        legend);
  if (atlases < 2) return;
  volume::Volume steps = r->dseg;  // confidence in ten steps, 1..10, where a voxel is labelled
  for (std::size_t q = 0; q < steps.voxels.size(); ++q)
    steps.voxels[q] =
        r->dseg.voxels[q] == 0.0f
            ? 0.0f
            : static_cast<float>(1 + std::clamp(static_cast<int>(10 * r->confidence.voxels[q]), 0, 9));
  std::vector<render::LegendEntry> scale;
  for (int b = 1; b <= 10; ++b) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f-%.1f", (b - 1) / 10.0, b / 10.0);
    scale.push_back({viridis((b - 0.5) / 10.0), text});
  }
  const RgbImage confidence =
      render::render_label_mosaic(t1, steps, [](int l) { return viridis((l - 0.5) / 10.0); }, 5, 0.85);
  r->confidence_slices = render::with_header(
      confidence, subject + ": label confidence",
      "share of the fused vote of " + std::to_string(atlases) + " atlases that went to each voxel's label", scale);
}

// Atlases fused in one transfer must share their label table.
void check_same_lut(const std::vector<LutEntry>& lut, const fs::path& dir, const std::vector<LutEntry>& first_lut,
                    const fs::path& first_dir) {
  bool same = lut.size() == first_lut.size();
  for (std::size_t i = 0; same && i < lut.size(); ++i)
    same = lut[i].index == first_lut[i].index && lut[i].name == first_lut[i].name;
  if (!same) {
    throw InvalidInputError((dir / "lut.tsv").string() + ": its label table differs from " +
                            (first_dir / "lut.tsv").string() +
                            "; atlases fused in one transfer must share one label table (use atlases of one "
                            "labelling protocol)");
  }
}

// ... and their levels.
void check_compatible(const std::vector<const Atlas*>& atlases) {
  const Atlas& first = *atlases.front();
  for (std::size_t k = 1; k < atlases.size(); ++k) {
    const Atlas& a = *atlases[k];
    check_same_lut(a.lut, a.dir, first.lut, first.dir);
    if (a.segmentation.levels.size() != first.segmentation.levels.size()) {
      throw InvalidInputError(a.dir.string() + ": the atlas has " + std::to_string(a.segmentation.levels.size()) +
                              " levels, " + first.dir.string() + " has " +
                              std::to_string(first.segmentation.levels.size()) +
                              "; build the atlases with the same --levels");
    }
  }
}

// One atlas: alignment, matching, map and its vote on the patient's level 0, and with
// `fit_adjacency` (the patient level 0's, for a weighted fusion) its local fit there.
// `threads` are this atlas's alignment's and vote's (several atlases side by side each get
// them all too, so that the last atlas's vote and fit use every core); `on_deform` (when
// set) is called as the deformation, which is single-threaded, begins.
AtlasTransfer map_one_atlas(const fs::path& patient, const SegmentResult& p,
                            const std::vector<int>& patient_concave, const std::vector<int>& patient_side,
                            const Atlas& atlas, const TransferOptions& o, int threads, bool whole_ribbon,
                            const mesh::VertexAdjacency* fit_adjacency,
                            const std::function<void()>& on_deform = {},
                            const volume::SteepVoxels* patient_voxels = nullptr,
                            const std::shared_future<void>* sides_ready = nullptr,
                            std::future<EarlyAlignment>* early = nullptr) {
  const auto& ps = p.segmentation;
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
  AtlasTransfer r;
  StageTimer timer(true);
  const auto& pm = p.surface.hierarchy.levels;
  matching::AtlasMapOptions recipe;
  recipe.alignment = o.alignment;
  recipe.alignment.threads = threads;
  recipe.match = o.match;
  recipe.deformation = o.deformation;
  recipe.sulcus_pairs = o.sulcus_pairs;
  matching::SegmentedLevels patient_levels{ps, {}};
  for (const auto& l : pm) patient_levels.meshes.emplace_back(l.mesh);
  matching::SegmentedLevels atlas_levels{atlas.segmentation, {atlas.meshes.begin(), atlas.meshes.end()}};
  const bool refuse = o.segment.surface.refuse_unlabelable && !o.segment.surface.force;
  recipe.min_agreement = refuse ? kMinAlignmentAgreement : 0.0;
  // The intensity pairs: the patient's steep voxels against the atlas's smoothed brain image
  // (an atlas built before it stored one has none: surface pairs only).
  std::shared_ptr<const volume::GradientSampler> atlas_image = atlas.image;
  matching::IntensityPairs intensity;
  if (patient_voxels != nullptr && !patient_voxels->points.empty() &&
      o.deformation.intensity_iterations > 0 && (atlas_image || !atlas.brain_image.voxels.empty())) {
    timer.begin("atlas image");
    if (!atlas_image)
      atlas_image = std::make_shared<const volume::GradientSampler>(
          volume::smooth(atlas.brain_image, o.segment.surface.smooth));
    intensity.points = patient_voxels->points;
    intensity.values = patient_voxels->values;
    intensity.atlas = [&atlas_image](const Eigen::Vector3d& x, double* v, Eigen::Vector3d* g) {
      return atlas_image->sample(x, v, g);
    };
    timer.end();
  } else if (o.deformation.intensity_iterations > 0 && !atlas_image && atlas.brain_image.voxels.empty() &&
             !o.segment.surface.quiet) {
    std::fprintf(
        stderr,
        "[brainmatch] note: %s stores no brain image (built before brainmatch stored one): its map uses "
        "the surface pairs only; rebuild it with `brainmatch atlas build` for the intensity pairs\n",
        atlas.dir.c_str());
  }
  bool timing = false;
  matching::AtlasMap mapped;
  EarlyAlignment aligned;
  if (early != nullptr && early->valid()) {
    timer.begin("align beside the segmentation (wait)");
    aligned = early->get();
    timer.end();
    if (aligned.error) std::rethrow_exception(aligned.error);
  }
  const bool aligned_beside = aligned.found;
  try {
    mapped = matching::map_onto_atlas(
        patient_levels, atlas_levels, recipe,
        [&](const char* stage) {
          if (timing) timer.end();
          timer.begin(stage);
          timing = true;
          if (on_deform && std::string(stage) == "deform") on_deform();
        },
        atlas_image ? &intensity : nullptr, aligned_beside ? &aligned.alignment : nullptr);
  } catch (const matching::AlignmentFailedError& e) {
    throw InvalidInputError(patient.string() + ": " + e.what() + " (atlas " + atlas.dir.string() +
                            "); check the image's orientation header and that it is a whole brain (--force "
                            "goes on anyway)");
  }
  timer.end();
  r.alignment_agreement = mapped.agreement;
  r.atlas_image = atlas_image != nullptr;
  r.alignment = std::move(mapped.alignment);
  r.levels = std::move(mapped.levels);
  r.map = std::move(mapped.map);
  timer.begin("vote");
  transfer::SurfaceTransferOptions surface = o.surface;
  surface.threads = threads;
  if (whole_ribbon) {
    surface.neighbours = o.surface.parcellation_neighbours;
    surface.voter_spacing_mm = o.surface.parcellation_voter_spacing_mm;
  }
  const auto atlas_concave = matching::concave_flags(atlas.segmentation.levels[0].curvature);
  // Each hemisphere's labels stay on it where the atlas knows its hemispheres.
  transfer::VertexSides sides;
  const bool by_side = !atlas.vertex_side.empty();
  if (sides_ready != nullptr && sides_ready->valid()) sides_ready->get();  // patient_side found beside
  if (by_side) sides = {patient_side, atlas.vertex_side};
  r.votes = transfer::surface_label_votes(
      pm[0].mesh, patient_concave, r.map, atlas.meshes[0], atlas_concave, atlas.vertex_labels, surface,
      by_side ? &sides : nullptr, atlas.vote_shortcut.neighbours > 0 ? &atlas.vote_shortcut : nullptr);
  r.hemisphere_vote = by_side;
  timer.end();
  if (fit_adjacency != nullptr) {
    timer.begin("fit");
    transfer::FitOptions fit = o.fit;
    fit.threads = threads;
    r.fit =
        transfer::local_fit({pm[0].mesh, p.segmentation.levels[0].curvature.normals, fit_adjacency}, r.map,
                            {atlas.meshes[0], atlas.segmentation.levels[0].curvature.normals}, fit);
    timer.end();
  }
  r.stage_seconds = timer.stages();
  return r;
}

// Everything after the patient's segmentation: each atlas's map and vote, then the labels.
// With a non-empty `out_dir`, the patient's segment files are written there beside the maps.
void match_and_transfer(const fs::path& patient, const volume::Volume& t1, const volume::Volume& smoothed,
                        const std::vector<const Atlas*>& atlases, const TransferOptions& o,
                        TransferResult* result, const fs::path& out_dir = {},
                        std::future<EarlyAlignment>* early = nullptr) {
  TransferResult& r = *result;
  check_compatible(atlases);
  StageTimer timer(o.segment.surface.quiet);
  const int threads = o.segment.surface.threads;
  const std::size_t count = atlases.size();
  // A parcellation of the whole cortex paints the whole ribbon; an atlas that labels only
  // some of it (coverage below one half) also decides how far its labels reach, and keeps
  // the narrow vote that does not erode thin labels.
  r.gated = false;
  for (const Atlas* a : atlases) r.gated = r.gated || a->ribbon_coverage < 0.5;
  // Volume atlases (every one of them) decide where their labels are (PaintOptions::volume_fill_mm).
  r.volume_atlas = true;
  for (const Atlas* a : atlases) r.volume_atlas = r.volume_atlas && a->label_kind == "volume";
  r.atlases.resize(count);
  const auto patient_concave = matching::concave_flags(r.patient.segmentation.levels[0].curvature);
  // The patient's hemispheres, for the vote of the atlases that know theirs.
  const auto& patient_mesh = r.patient.surface.hierarchy.levels[0].mesh;
  // With one atlas they are found beside its alignment and deformation (below); its vote waits.
  std::vector<int> patient_side;
  const bool need_sides =
      std::any_of(atlases.begin(), atlases.end(), [](const Atlas* a) { return !a->vertex_side.empty(); });
  const bool background = worker_count(threads) >= 2;
  const auto find_sides = [&](const mesh::VertexAdjacency* adjacency) {
    patient_side = hemisphere::vertex_sides(
        hemisphere::split_hemispheres(patient_mesh, r.patient.surface.midsagittal.plane, {}, adjacency),
        patient_mesh.vertex_count());
  };
  const bool sides_beside = need_sides && background && count == 1;
  if (need_sides && !sides_beside) find_sides(nullptr);
  // The patient's files do not depend on the maps: with two threads or more they are written
  // beside them while nothing changes r.patient, on one thread of their own. With one atlas
  // they start with its deformation (single-threaded; the alignment before it and the vote
  // after it take all the threads); with several, at once.
  std::future<double> segment_files;
  const auto start_patient_files = [&] {
    if (out_dir.empty() || worker_count(threads) < 2) return;
    segment_files = std::async(std::launch::async, [&] {
      lower_thread_priority();  // waited for after the painting only
      SegmentJobOptions one = o.segment;
      one.surface.threads = 1;
      const double seconds = write_segment_data(out_dir, r.patient, one, nullptr, nullptr);
      PatientGeometry g = patient_geometry(r.patient);  // nothing else writes these two until .get()
      r.level0_depth = std::move(g.level0_depth);
      r.second_nearest = std::move(g.second_nearest);
      return seconds;
    });
  };
  // The ribbon voxels and their nearest vertices do not depend on the labels: found beside
  // the maps, at the priority of the patient's files (waited for before the painting).
  transfer::PaintOptions paint = o.paint;
  paint.threads = threads;
  paint.surface_tree = r.patient.surface.level0_tree;  // checked to hold level 0's vertices
  paint.ribbon_low =
      volume::ribbon_floor(r.patient.surface.isovalue);  // inside the brain; the atlas gate decides about CSF
  paint.ribbon_high = r.patient.surface.isovalue.white;
  std::future<transfer::RibbonVoxels> ribbon;
  // So are the adjacencies of level 0 (for the fusion and the hemisphere files; several
  // atlases fused by their fit need it at once, below) and of the second surface.
  const bool adjacency_first = count > 1 && o.fusion.method == transfer::FusionMethod::kWeighted;
  std::shared_future<void> level0_ready;  // the adjacencies, and with one atlas its sides
  if (background) {
    ribbon = std::async(std::launch::async, [&] {
      lower_thread_priority();
      transfer::PaintOptions one = paint;
      one.threads = 1;
      return transfer::find_ribbon_voxels(t1, patient_mesh, one);
    });
    level0_ready = std::async(std::launch::async,
                              [&] {  // nothing else uses what it writes until it is ready
                                lower_thread_priority();
                                if (!adjacency_first)
                                  r.level0_adjacency = mesh::build_adjacency(patient_mesh);
                                if (sides_beside) find_sides(adjacency_first ? nullptr : &r.level0_adjacency);
                                const auto& second = r.patient.surface.second_surface;
                                if (!second.faces.empty()) r.second_adjacency = mesh::build_adjacency(second);
                              })
                       .share();
  }
  // The patient's side of the intensity pairs, shared by every atlas.
  volume::SteepVoxels steep;
  if (o.deformation.intensity_iterations > 0)
    steep =
        volume::steep_voxels(smoothed, o.intensity_voxel_share, static_cast<std::size_t>(o.intensity_voxels));
  // The patient level 0's adjacency: built once, for the fit weights and then the fusion's
  // vote diffusion and smoothing (or the single atlas's).
  mesh::VertexAdjacency adjacency;  // several atlases fused by their fit: built here
  timer.begin(count == 1 ? "map" : "map " + std::to_string(count) + " atlases");
  if (count == 1) {
    r.atlases[0] =
        map_one_atlas(patient, r.patient, patient_concave, patient_side, *atlases[0], o, threads, !r.gated,
                      nullptr, start_patient_files, &steep, sides_beside ? &level0_ready : nullptr,
                      early != nullptr && early->valid() ? early : nullptr);
  } else {
    start_patient_files();
    const bool weighted = o.fusion.method == transfer::FusionMethod::kWeighted;
    if (adjacency_first) adjacency = mesh::build_adjacency(patient_mesh);
    std::vector<std::function<void()>> jobs;
    for (std::size_t k = 0; k < count; ++k)
      jobs.emplace_back([&, k] {
        r.atlases[k] = map_one_atlas(patient, r.patient, patient_concave, patient_side, *atlases[k], o,
                                     threads, !r.gated, weighted ? &adjacency : nullptr, {}, &steep);
      });
    run_jobs(jobs, threads);
  }
  timer.end();
  // The patient's files may still be written (they read r.patient): their wait comes after
  // the painting, which reads r.patient too but writes only the labels; so do these warnings.
  std::vector<std::string> failed_alignments;
  for (std::size_t k = 0; k < count; ++k) {
    if (r.atlases[k].alignment_agreement >= kMinAlignmentAgreement) continue;
    const std::string problem = "the global alignment onto the atlas " + atlases[k]->dir.string() +
                                " looks failed (" +
                                std::to_string(static_cast<int>(std::lround(100 * r.atlases[k].alignment_agreement))) +
                                " % of the surface carried onto the atlas's); the labels are unreliable";
    failed_alignments.push_back(problem);
    if (!o.segment.surface.quiet)
      std::fprintf(stderr, "[brainmatch] warning: %s: %s\n", patient.c_str(), problem.c_str());
  }
  const auto& pm = r.patient.surface.hierarchy.levels;
  timer.begin("fuse");
  std::vector<const transfer::LabelVotes*> votes;
  for (const auto& a : r.atlases) votes.push_back(&a.votes);
  transfer::FusionOptions fusion = o.fusion;
  fusion.smoothing_passes = o.surface.smoothing_passes;
  fusion.diffusion_passes = r.gated ? o.surface.diffusion_passes : o.surface.parcellation_diffusion_passes;
  fusion.threads = threads;
  if (level0_ready.valid()) level0_ready.get();
  if (adjacency.offsets.empty())
    adjacency = r.level0_adjacency.offsets.empty() ? mesh::build_adjacency(patient_mesh)
                                                   : std::move(r.level0_adjacency);
  std::vector<std::vector<double>> weights;  // each atlas's local fit, computed with its map
  if (count > 1 && fusion.method == transfer::FusionMethod::kWeighted)
    for (const auto& a : r.atlases) weights.push_back(a.fit);
  if (count == 1) {
    // One atlas: its own labels (the same as before fusion existed), its vote share as the confidence.
    const auto& v0 = r.atlases[0].votes;
    r.vertex_labels = transfer::smooth_vertex_labels(
        adjacency,
        fusion.diffusion_passes > 0
            ? transfer::diffuse_label_votes(adjacency, v0, fusion.diffusion_passes, threads).best
            : v0.best,
        fusion.smoothing_passes);
    r.vertex_confidence.assign(r.vertex_labels.size(), 0.0f);
    for (std::size_t v = 0; v < r.vertex_labels.size(); ++v)
      for (int i = v0.offsets[v]; i < v0.offsets[v + 1]; ++i)
        if (v0.labels[i] == r.vertex_labels[v]) r.vertex_confidence[v] = static_cast<float>(v0.shares[i]);
  } else {
    auto fused = transfer::fuse_surface_labels(pm[0].mesh, votes, weights, fusion, &adjacency);
    r.vertex_labels = std::move(fused.labels);
    r.vertex_confidence = std::move(fused.confidence);
  }
  r.level0_adjacency = std::move(adjacency);  // for the hemisphere files
  timer.end();
  timer.begin("paint");
  std::vector<transfer::AtlasView> views;
  for (std::size_t k = 0; k < count; ++k) {
    const auto* map = &r.atlases[k].map;
    views.push_back({[map](const Eigen::Vector3d& x) { return map->apply(x); }, &atlases[k]->labels});
    const Atlas* a = atlases[k];
    if (a->image && std::isfinite(a->pial_isovalue))
      views.back().tissue = [a](const Eigen::Vector3d& y) {
        double v = 0;
        Eigen::Vector3d g;
        return a->image->sample(y, &v, &g) ? transfer::tissue_class(v, a->pial_isovalue, a->white_isovalue)
                                           : transfer::kUnknown;
      };
  }
  // The patient's tissue classes (its smoothed image, as the atlas's), for a volume atlas's fill.
  std::vector<transfer::TissueClass> patient_tissue;
  r.fill_by_tissue = r.volume_atlas && !o.paint.fill_anywhere && smoothed.voxels.size() == t1.voxels.size() &&
                     std::all_of(views.begin(), views.end(), [](const auto& v) { return bool(v.tissue); });
  if (r.fill_by_tissue) {
    const auto& iso = r.patient.surface.isovalue;
    patient_tissue.resize(smoothed.voxels.size());
    for (std::size_t q = 0; q < smoothed.voxels.size(); ++q)
      patient_tissue[q] = transfer::tissue_class(smoothed.voxels[q], iso.pial, iso.white);
  }
  r.dseg = transfer::paint_ribbon(
      ribbon.valid() ? ribbon.get() : transfer::find_ribbon_voxels(t1, pm[0].mesh, paint), r.vertex_labels,
      paint, r.gated ? views : std::vector<transfer::AtlasView>{}, &r.vertex_confidence, &r.confidence);
  const std::set<int>& volume_labels = atlases[0]->volume_labels;
  // The labels through the map reach as far as the atlas's own do, up to volume_reach_mm
  // beyond the brain (a volume atlas labels the CSF around the brain as well).
  brainmask::Mask region;
  if (!volume_labels.empty()) {
    region = brainmask::dilate(r.patient.surface.brain.mask, paint.volume_reach_mm, threads);
    if (region.inside.size() != t1.voxels.size())
      throw InvalidInputError(patient.string() + ": internal: the brain mask and the image grids differ");
  }
  transfer::paint_volume_labels(t1, paint, views, volume_labels, &r.dseg, &r.confidence,
                                volume_labels.empty() ? nullptr : &region.inside, r.volume_atlas,
                                patient_tissue.empty() ? nullptr : &patient_tissue);
  if (o.segment.pictures) draw_label_pictures(t1, atlases[0]->lut, count, &r);
  timer.end();
  if (segment_files.valid()) r.segment_files_seconds = segment_files.get();
  for (auto& problem : failed_alignments) r.patient.surface.warnings.push_back(std::move(problem));
  r.stage_seconds = timer.stages();
  if (count == 1) {  // one atlas: its own stages in place of "map"
    auto stages = r.atlases[0].stage_seconds;
    for (const auto& st : r.stage_seconds)
      if (st.first != "map") stages.push_back(st);
    r.stage_seconds = std::move(stages);
  }
}

}  // namespace

TransferResult run_transfer(const fs::path& patient, const std::vector<const Atlas*>& atlases,
                            const TransferOptions& o) {
  if (atlases.empty()) throw InvalidInputError("transfer: no atlas given");
  TransferResult r;
  volume::Volume t1, smoothed;  // the patient image as read, for the ribbon painting; smoothed
  r.patient = run_segment(patient, o.segment, &t1, &smoothed);
  match_and_transfer(patient, t1, smoothed, atlases, o, &r);
  return r;
}

TransferResult run_transfer(const fs::path& patient, const std::vector<fs::path>& atlas_dirs,
                            const TransferOptions& o, std::vector<Atlas>* atlases, const fs::path& out_dir) {
  if (atlas_dirs.empty()) throw InvalidInputError("transfer: no atlas given");
  // A wrong atlas, or atlases of different label tables, fail before any work.
  std::vector<LutEntry> first_lut;
  for (const auto& d : atlas_dirs) {
    check_atlas_manifest(d);
    const auto lut = read_lut(d / "lut.tsv");
    if (d == atlas_dirs.front()) {
      first_lut = lut;
    } else {
      check_same_lut(lut, d, first_lut, atlas_dirs.front());
    }
  }
  TransferResult r;
  volume::Volume t1, smoothed;
  atlases->clear();
  const auto load_all = [&atlas_dirs, &o] {
    std::vector<Atlas> loaded;
    for (const auto& d : atlas_dirs) {
      loaded.push_back(load_atlas(d));
      if (o.deformation.intensity_iterations > 0)
        prepare_atlas_image(&loaded.back(), o.segment.surface.smooth);
    }
    return loaded;
  };
  // With one atlas, its alignment (the coarsest levels only) runs beside the patient's
  // segmentation, which leaves a core idle for much of its time; the atlases are then in
  // place once `loaded` is. Declared in this order so that `early` is waited for (its
  // destructor) before what it reads goes.
  std::future<std::vector<Atlas>> loading;
  std::promise<void> loaded_promise;
  std::future<void> loaded;
  std::future<EarlyAlignment> early;
  if (worker_count(o.segment.surface.threads) < 2) {
    *atlases = load_all();
    r.patient = run_segment(patient, o.segment, &t1, &smoothed);
  } else {
    loading = std::async(std::launch::async, [&load_all] {
      // Needed at the alignment, after the segmentation: at the lowest priority it takes the
      // cores the segmentation leaves idle (N4's fit) instead of slowing the segmentation down.
      // With the patient's files and the brain-mask pictures also lowered, OASIS-02 onto
      // oasis-01 5.97 -> 5.77 s (medians of 5, interleaved, the same bytes); five atlases
      // 14.55 -> 14.62 s (medians of 5: the same).
      lower_thread_priority();
      return load_all();
    });
    const auto align_beside = [&](const SurfaceResult& surface) {
      if (atlas_dirs.size() != 1 || surface.hierarchy.levels.empty()) return;
      loaded = loaded_promise.get_future();
      early = std::async(std::launch::async, [&, coarse = surface.hierarchy.levels.back().mesh] {
        try {
          *atlases = loading.get();
          loaded_promise.set_value();
        } catch (...) {
          loaded_promise.set_exception(std::current_exception());
          return EarlyAlignment{};
        }
        EarlyAlignment a;
        try {
          const Atlas& atlas = atlases->front();
          if (atlas.meshes.empty() || atlas.segmentation.levels.empty()) return a;  // refused later
          matching::AlignmentOptions options = o.alignment;
          options.threads = o.segment.surface.threads;
          const auto normals = curvature::compute_curvature(coarse).normals;  // as the segmentation's
          a.alignment = matching::align_surfaces(
              {coarse.vertices, normals},
              {atlas.meshes.back().vertices, atlas.segmentation.levels.back().curvature.normals}, options);
          a.found = true;
        } catch (...) {
          a.error = std::current_exception();
        }
        return a;
      });
    };
    try {
      r.patient = run_segment(patient, o.segment, &t1, &smoothed, align_beside);
    } catch (...) {
      if (early.valid()) {
        early.wait();
      } else {
        loading.wait();
      }
      throw;
    }
    if (loaded.valid()) {
      loaded.get();
    } else {
      *atlases = loading.get();
    }
  }
  std::vector<const Atlas*> view;
  for (const auto& a : *atlases) view.push_back(&a);
  match_and_transfer(patient, t1, smoothed, view, o, &r, out_dir, &early);
  return r;
}

std::vector<fs::path> read_atlas_list(const fs::path& file) {
  require_regular_file(file, "an atlas list");
  std::ifstream in(file);
  if (!in) throw InvalidInputError(file.string() + ": cannot read the atlas list; give a text file, one atlas folder a line");
  std::vector<fs::path> dirs;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (first) line = without_bom(line);
    first = false;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    std::size_t b = 0;
    while (b < line.size() && (line[b] == ' ' || line[b] == '\t')) ++b;
    line = line.substr(b);
    if (line.empty() || line[0] == '#') continue;
    fs::path d(line);
    dirs.push_back(d.is_relative() ? file.parent_path() / d : d);
  }
  if (dirs.empty()) throw InvalidInputError(file.string() + ": the atlas list names no atlas folder; one folder a line");
  return dirs;
}

}  // namespace brainmatch::pipeline
