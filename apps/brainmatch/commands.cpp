#include "commands.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/png.h"
#include "brainmatch/phantom/phantom.h"
#include "brainmatch/pipeline/compare_pipeline.h"
#include "brainmatch/pipeline/segment_pipeline.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/pipeline/transfer_pipeline.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/slice_check.h"

namespace brainmatch::app {

namespace fs = std::filesystem;

namespace {

std::vector<double> parse_list(const std::string& text, const std::string& option) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InvalidInputError(option + ": '" + item + "' is not a number (expected e.g. " +
                              (option == "--levels" ? "100,50,20,8" : "80,90,100") + ")");
    }
  }
  if (out.empty()) throw InvalidInputError(option + " needs at least one value");
  return out;
}

// --levels "100,50,20,8" (percentages) into the hierarchy's vertex fractions; empty: keep.
void apply_levels(const std::string& levels, hierarchy::HierarchyOptions* h) {
  if (levels.empty()) return;
  h->fractions.clear();
  for (double p : parse_list(levels, "--levels")) h->fractions.push_back(p / 100.0);
}

// "71-78,41,42": integers and inclusive ranges, comma-separated.
std::vector<int> parse_label_list(const std::string& text, const std::string& option) {
  std::vector<int> out;
  std::stringstream in(text);
  std::string item;
  const auto bad = [&] {
    return InvalidInputError(option + " '" + text + "': expected labels and ranges such as 71-78,41,42");
  };
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      const int a = std::stoi(item, &used);
      int b = a;
      if (used < item.size()) {
        if (item[used] != '-') throw bad();
        const std::string rest = item.substr(used + 1);
        std::size_t used2 = 0;
        b = std::stoi(rest, &used2);
        if (used2 != rest.size()) throw bad();
      }
      if (a < 1 || b < a) throw bad();
      for (int l = a; l <= b; ++l) out.push_back(l);
    } catch (const std::logic_error&) {
      throw bad();
    }
  }
  if (out.empty()) throw bad();
  return out;
}

std::string joined(const std::vector<std::string>& args) {
  std::string s = "brainmatch";
  for (const auto& a : args) s += " " + a;
  return s;
}

// Options shared by every command that reads an image.
struct ImageArgs {
  std::string image;
  std::string out;
  int volume = -1;
  std::string series;
  double max_memory_gb = 8.0;
  double smooth_sigma = 0.0;
  bool no_smooth = false;
  std::string surface = "white";
  int threads = 0;
  std::string skull_strip = "auto";
  std::string brain_mask;
  bool no_bias_correction = false;
  bool force = false;

  void add(CLI::App* cmd) {
    cmd->add_option("IMAGE", image, "T1 image: NIfTI, DICOM series folder, NRRD, MHA, MINC")->required();
    cmd->add_option("-o,--output", out, "output folder")->required();
    cmd->add_option("--volume", volume, "which volume (0-based) of a 4-D image");
    cmd->add_option("--series", series, "which DICOM series (UID) when the folder holds several");
    cmd->add_option("--max-memory-gb", max_memory_gb, "refuse images larger than this (default 8)");
    cmd->add_option("--smooth-sigma", smooth_sigma,
                    "Gaussian sigma in mm (default: 3x3x3 discrete Gaussian)");
    cmd->add_flag("--no-smooth", no_smooth, "do not smooth the volume");
    cmd->add_option("--surface", surface, "white (grey/white boundary, default) or pial (CSF/grey)")
        ->check(CLI::IsMember({"white", "pial"}));
    cmd->add_option("--threads", threads, "worker threads, 0: one per core (outputs do not depend on it)");
    cmd->add_option("--skull-strip", skull_strip,
                    "auto (default: decide from the image), yes (a head: extract the brain) or no "
                    "(already skull-stripped)")
        ->check(CLI::IsMember({"auto", "yes", "no"}));
    cmd->add_option("--brain-mask", brain_mask,
                    "brain mask from elsewhere (any grid, resampled through its header); wins over "
                    "--skull-strip");
    cmd->add_flag("--no-bias-correction", no_bias_correction, "do not correct the bias field (N4)");
    cmd->add_flag("--force", force,
                  "go on with an image that does not look like a whole-brain T1 (the run is marked in "
                  "run.json)");
  }

  pipeline::SurfaceOptions options() const {
    pipeline::SurfaceOptions o;
    o.read.volume_index = volume;
    o.read.series_uid = series;
    o.read.max_memory_gb = max_memory_gb;
    o.smooth.enabled = !no_smooth;
    o.smooth.sigma_mm = smooth_sigma;
    o.isovalue.surface = surface == "pial" ? volume::SurfaceKind::kPial : volume::SurfaceKind::kWhite;
    o.threads = threads;
    o.brainmask.skull_strip = skull_strip == "yes"  ? brainmask::SkullStrip::kYes
                              : skull_strip == "no" ? brainmask::SkullStrip::kNo
                                                    : brainmask::SkullStrip::kAuto;
    o.brainmask.mask_file = brain_mask;
    o.brainmask.bias_correction = !no_bias_correction;
    o.force = force;
    return o;
  }
};

int surface_command(const ImageArgs& a, const std::string& iso, const std::string& levels,
                    const std::string& command_line) {
  pipeline::SurfaceOptions o = a.options();
  if (!iso.empty()) {
    const auto v = parse_list(iso, "--iso");
    if (v.size() != 1) throw InvalidInputError("--iso takes one value for the surface command");
    o.isovalue.iso = v[0];
  }
  apply_levels(levels, &o.hierarchy);
  o.validate();
  pipeline::check_output_folder(a.out);
  const auto result = pipeline::run_surface(a.image, o);
  pipeline::write_surface_outputs(a.out, result, o, command_line);
  std::fprintf(stderr, "[brainmatch] wrote %zu surface levels to %s/surf/ and %s/run.json\n",
               result.hierarchy.levels.size(), a.out.c_str(), a.out.c_str());
  return 0;
}

int compare_command(const std::string& a, const std::string& b, const std::string& out,
                    const std::string& levels, const std::string& command_line) {
  pipeline::CompareOptions o;
  o.segment.pictures = false;
  o.segment.surface.quiet = true;
  apply_levels(levels, &o.segment.surface.hierarchy);
  pipeline::check_output_folder(out);
  const auto r = pipeline::run_compare(a, b, o);
  pipeline::write_compare_outputs(out, r, command_line);
  const auto& coarse = r.similarity.back();
  std::fprintf(
      stderr,
      "[brainmatch] compare: coarsest level %d/%d sulci, %d matched (%.0f %%), mean residual %.2f mm, "
      "edit distance %.3f; wrote %s/similarity.tsv, similarity.json and match/\n",
      coarse.nodes_a, coarse.nodes_b, coarse.matched, 100 * coarse.fraction_matched, coarse.mean_residual_mm,
      coarse.edit_distance, out.c_str());
  return 0;
}

std::filesystem::path default_atlas_dir() {
  if (const char* env = std::getenv("BRAINMATCH_ATLAS")) return env;
  // build/bin/brainmatch -> build/atlas/colin27-aal (scripts/setup builds it there).
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path("build/atlas/colin27-aal")
            : exe.parent_path().parent_path() / "atlas" / "colin27-aal";
}

int atlas_build_command(const std::string& t1, const std::string& labels, const std::string& lut,
                        const std::string& out, const std::string& levels, const std::string& volume_labels,
                        const std::string& command_line) {
  pipeline::AtlasBuildOptions o;
  o.segment.surface.quiet = false;
  o.segment.surface.refuse_unlabelable = true;
  if (!volume_labels.empty()) o.volume_labels = parse_label_list(volume_labels, "--volume-labels");
  apply_levels(levels, &o.segment.surface.hierarchy);
  pipeline::build_atlas(t1, labels, lut, out, o, command_line);
  std::fprintf(
      stderr, "[brainmatch] atlas written to %s/ (manifest.json, labels.nii.gz, lut.tsv, surfaces, graphs)\n",
      out.c_str());
  return 0;
}

int transfer_command(const ImageArgs& a, const std::string& atlas_dir, bool no_pictures, double ribbon_mm,
                     double reverse_weight, bool no_sulcus_pairs, const std::string& command_line) {
  pipeline::TransferOptions o;
  o.sulcus_pairs = !no_sulcus_pairs;
  if (!(ribbon_mm > 0)) throw InvalidInputError("--ribbon-mm must be positive (millimetres)");
  o.paint.ribbon_mm = ribbon_mm;
  if (!(reverse_weight >= 0)) throw InvalidInputError("--reverse-pairs must be a non-negative weight");
  o.deformation.reverse_weight = reverse_weight;
  o.segment.surface = a.options();
  o.segment.surface.refuse_unlabelable = true;
  o.segment.pictures = !no_pictures;
  o.segment.validate();
  pipeline::check_output_folder(a.out);
  const auto dir = atlas_dir.empty() ? default_atlas_dir() : std::filesystem::path(atlas_dir);
  pipeline::Atlas atlas;
  const auto r = pipeline::run_transfer(a.image, dir, o, &atlas);
  pipeline::write_transfer_outputs(a.out, r, atlas, o, command_line);
  std::fprintf(
      stderr,
      "[brainmatch] transfer: %zu of %zu coarse patient sulci matched; labels in %s/labels/dseg.nii.gz "
      "(+ dseg.tsv), surface labels in %s/label/level-0.atlas.label.gii, stats.tsv, qc/\n",
      r.levels.back().matches.size(), r.patient.segmentation.levels.back().nodes.size(), a.out.c_str(),
      a.out.c_str());
  return 0;
}

int segment_command(const ImageArgs& a, const std::string& iso, const std::string& levels,
                    pipeline::SegmentJobOptions o, const std::string& command_line) {
  o.surface = a.options();
  if (!iso.empty()) {
    const auto v = parse_list(iso, "--iso");
    if (v.size() != 1) throw InvalidInputError("--iso takes one value for the segment command");
    o.surface.isovalue.iso = v[0];
  }
  apply_levels(levels, &o.surface.hierarchy);
  o.validate();
  pipeline::check_output_folder(a.out);
  pipeline::run_and_write_segment(a.image, a.out, o, command_line);
  std::fprintf(stderr,
               "[brainmatch] wrote surfaces, labels, curvature, graphs and pictures to %s/ (see run.json)\n",
               a.out.c_str());
  return 0;
}

int phantom_command(phantom::PhantomOptions o, const std::string& out, const std::string& spacing) {
  if (!spacing.empty()) {
    const auto v = parse_list(spacing, "--spacing");
    if (v.size() != 3) throw InvalidInputError("--spacing takes three voxel sizes in mm, e.g. 1.2,1.5,1.8");
    o.spacing = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  o.validate();
  pipeline::check_output_folder(out);
  const auto p = phantom::make_phantom(o);
  phantom::write_phantom(out, p, o);
  std::fprintf(stderr,
               "[brainmatch] phantom with %zu planted sulci written to %s/ (t1.nii.gz, labels.nii.gz, "
               "sulci.json, deformation.json)\n",
               p.sulci.size(), out.c_str());
  return 0;
}

int brainmask_command(const ImageArgs& a, const std::string& command_line) {
  pipeline::SurfaceOptions o = a.options();
  o.validate();
  pipeline::check_output_folder(a.out);
  const auto r = pipeline::run_brain_mask(a.image, o);
  pipeline::write_brain_mask_job(a.out, r, o, command_line);
  std::fprintf(stderr,
               "[brainmatch] brainmask: %s, %.0f ml; wrote %s/mask/brainmask.nii.gz, mask/brain.nii.gz, "
               "qc/brainmask.png and run.json\n",
               r.brain.decision.c_str(), r.brain.brain_ml, a.out.c_str());
  return 0;
}

int isovalue_check_command(const ImageArgs& a, const std::string& iso) {
  pipeline::SurfaceOptions o = a.options();
  o.validate();
  pipeline::check_output_folder(a.out);
  const auto job = pipeline::run_brain_mask(a.image, o);
  const volume::Volume& original = job.image;
  const volume::Volume smoothed = volume::smooth(original, o.smooth);
  const auto choice = volume::choose_isovalue(original, smoothed, o.isovalue);
  std::vector<double> values;
  if (iso.empty()) {
    values = {choice.pial, choice.white};
  } else {
    values = parse_list(iso, "--iso");
  }
  std::string table = "isovalue\tpicture\tnote\n";
  for (double v : values) {
    char name[64];
    std::snprintf(name, sizeof(name), "iso-%g.png", v);
    write_png(fs::path(a.out) / name, volume::render_isovalue_check(smoothed, v));
    std::string note;
    if (v == choice.white) note = "automatic white (grey/white)";
    if (v == choice.pial) note = "automatic pial (CSF/grey)";
    table += std::to_string(v) + "\t" + name + "\t" + note + "\n";
    std::fprintf(stderr, "[brainmatch] %s/%s: isovalue %g %s\n", a.out.c_str(), name, v, note.c_str());
  }
  write_file_atomically(fs::path(a.out) / "isovalues.tsv", table);
  return 0;
}

struct CohortArgs {
  std::string input, out, collect, atlas, engine = "local", surface = "white", levels;
  std::vector<std::string> participants;
  int jobs = 0, threads = 0;
  double smooth_sigma = 0;
  bool no_smooth = false, no_pictures = false, force = false;
  std::string skull_strip = "auto";
  bool no_bias_correction = false, force_unfit = false;
  cohort::SlurmOptions slurm;
};

int cohort_command(const CohortArgs& a, const std::string& command_line) {
  if (!a.collect.empty()) {
    const auto plan = cohort::read_plan(a.collect);
    return cohort::report(plan, cohort::collect(plan, a.jobs));
  }
  if (a.input.empty() || a.out.empty())
    throw InvalidInputError("cohort needs INPUT (a BIDS folder or a TSV list) and -o OUT, or --collect OUT");
  cohort::CohortOptions o;
  o.atlas = a.atlas.empty() ? default_atlas_dir() : fs::path(a.atlas);
  o.surface = a.surface;
  o.smooth = !a.no_smooth;
  o.smooth_sigma_mm = a.smooth_sigma;
  o.pictures = !a.no_pictures;
  o.skull_strip = a.skull_strip;
  o.bias_correction = !a.no_bias_correction;
  o.force = a.force_unfit;
  if (!a.levels.empty()) o.levels = parse_list(a.levels, "--levels");
  if (a.jobs < 0) throw InvalidInputError("--jobs must be positive (0: one per core)");
  if (a.engine == "slurm" && !a.slurm.dry_run) cohort::check_slurm_available();
  const auto plan = cohort::make_plan(a.input, a.out, a.participants, o, command_line);
  cohort::write_plan(plan);
  if (a.engine == "slurm") {
    cohort::SlurmOptions s = a.slurm;
    s.force = a.force;
    return cohort::run_slurm(plan, s);
  }
  cohort::LocalOptions l;
  l.jobs = a.jobs;
  l.threads = a.threads;
  l.force = a.force;
  return cohort::run_local(plan, l);
}

}  // namespace

int run(const std::vector<std::string>& args) {
  CLI::App app{"brainmatch: maps a brain atlas onto a patient's brain through the folds of the cortex"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "brainmatch " + version());

  ImageArgs surface_args;
  std::string surface_iso, levels;
  auto* surface = app.add_subcommand("surface", "T1 image -> clean isosurface -> multiresolution hierarchy");
  surface_args.add(surface);
  surface->add_option("--iso", surface_iso, "isovalue (default: automatic from tissue intensities)");
  surface->add_option("--levels", levels, "vertex percentages of the levels (default 100,50,20,8)");

  ImageArgs segment_args;
  std::string segment_iso, segment_levels;
  pipeline::SegmentJobOptions segment_options;
  bool no_pictures = false;
  auto* segment =
      app.add_subcommand("segment", "surface, then curvature classes, hierarchical sulci and sulcus graphs");
  segment_args.add(segment);
  segment->add_option("--iso", segment_iso, "isovalue (default: automatic from tissue intensities)");
  segment->add_option("--levels", segment_levels, "vertex percentages of the levels (default 100,50,20,8)");
  segment->add_option("--graph-steps", segment_options.segment.graph_steps,
                      "contour-growing steps (rings) that may separate two related sulci (default 12)");
  segment->add_option("--graph-gap-mm", segment_options.segment.graph_gap_mm,
                      "longest geodesic gap between two related sulci, mm (default 19)");
  segment->add_option("--extension-mm", segment_options.segment.extension_mm,
                      "how far a fine sulcus may reach beyond its parent's footprint, mm (default 4)");
  segment->add_option("--merge-pass-depth", segment_options.segment.merge_pass_depth_mm,
                      "coarsest level: merge sulci whose contours meet this deep below the convex hull, "
                      "mm (default 0: off)");
  segment->add_option("--merge-touching", segment_options.segment.merge_touching_mm,
                      "merge coarsest-level sulci whose finest-level sulci touch along a front this long, "
                      "mm (default 2; 0: off)");
  segment->add_option(
      "--min-sulcus-depth", segment_options.segment.min_sulcus_depth_mm,
      "coarsest level: drop sulci shallower than this below the convex hull, mm (default 1.5)");
  segment->add_option("--min-sulcus-area", segment_options.segment.min_sulcus_area_mm2,
                      "smallest sulcus kept, mm^2 (default 40)");
  segment->add_option("--smoothing-passes", segment_options.segment.smoothing_passes,
                      "area-weighted 1-ring averaging passes of the mean curvature (default 0)");
  segment->add_option("--majority-passes", segment_options.segment.majority_passes,
                      "then 1-ring majority filter passes on concave/convex (default 0)");
  segment->add_flag("--no-pictures", no_pictures, "do not render qc/ pictures");

  phantom::PhantomOptions phantom_options;
  std::string phantom_out, phantom_spacing;
  auto* phantom_cmd =
      app.add_subcommand("phantom", "synthetic brain-like T1 with planted sulci and ground truth");
  phantom_cmd->add_option("-o,--output", phantom_out, "output folder")->required();
  phantom_cmd->add_option("--seed", phantom_options.seed, "random seed (same seed, same bytes)");
  phantom_cmd->add_option("--sulci", phantom_options.sulci, "number of planted sulci, 6..30 (default 12)");
  phantom_cmd->add_option("--voxel-mm", phantom_options.voxel_mm, "isotropic voxel size in mm (default 1.5)");
  phantom_cmd->add_option("--spacing", phantom_spacing,
                          "anisotropic voxel size x,y,z in mm (overrides --voxel-mm)");
  phantom_cmd->add_option("--oblique-deg", phantom_options.oblique_deg, "rotate the voxel grid (degrees)");
  phantom_cmd->add_flag("--mirrored", phantom_options.mirrored, "negative-determinant voxel-to-world map");
  phantom_cmd->add_option("--noise", phantom_options.noise,
                          "Gaussian noise sigma, fraction of white (default 0)");
  phantom_cmd->add_option("--bias", phantom_options.bias,
                          "bias field amplitude, e.g. 0.1 for +-10 % (default 0)");
  phantom_cmd->add_flag("--head", phantom_options.head,
                        "grow a head: CSF, skull, muscle and fat shells; Rician noise everywhere");
  phantom_cmd->add_option("--deform-mm", phantom_options.deform_mm,
                          "known smooth deformation (rigid + nonlinear), largest displacement in mm");

  ImageArgs brainmask_args;
  auto* brainmask_cmd = app.add_subcommand(
      "brainmask", "find the brain (skull-stripping a head), correct the bias field, write the mask");
  brainmask_args.add(brainmask_cmd);

  ImageArgs check_args;
  std::string check_iso;
  auto* check = app.add_subcommand("isovalue-check",
                                   "PNG slices with the isosurface cross-section in red, one per isovalue");
  check_args.add(check);
  check->add_option("--iso", check_iso, "comma-separated isovalues (default: the automatic pial and white)");

  std::string compare_a, compare_b, compare_out, compare_levels;
  auto* compare =
      app.add_subcommand("compare", "segment two images and match their sulcus graphs coarse to fine");
  compare->add_option("A", compare_a, "first T1 image or segment/transfer output folder (aligned onto B)")
      ->required();
  compare->add_option("B", compare_b, "second T1 image or segment/transfer output folder")->required();
  compare->add_option("-o,--output", compare_out, "output folder")->required();
  compare->add_option("--levels", compare_levels, "vertex percentages of the levels (default 100,50,20,8)");

  std::string atlas_t1, atlas_labels, atlas_lut, atlas_out, atlas_levels, atlas_volume_labels;
  auto* atlas_cmd = app.add_subcommand("atlas", "atlas tools");
  auto* atlas_build = atlas_cmd->add_subcommand("build", "segment an atlas T1 and store what transfer needs");
  atlas_cmd->require_subcommand(1);
  atlas_build->add_option("--t1", atlas_t1, "atlas T1 image")->required();
  atlas_build->add_option("--labels", atlas_labels, "label map on the T1's grid (NIfTI)")->required();
  atlas_build->add_option("--lut", atlas_lut, "look-up table: TSV index/name[/color] or mricron .nii.txt")
      ->required();
  atlas_build->add_option("-o,--output", atlas_out, "atlas folder")->required();
  atlas_build->add_option("--levels", atlas_levels, "vertex percentages of the levels (default 100,50,20,8)");
  atlas_build->add_option(
      "--volume-labels", atlas_volume_labels,
      "labels that are not cortical (deep nuclei), carried through the dense map, e.g. 71-78");

  ImageArgs transfer_args;
  std::string transfer_atlas;
  bool transfer_no_pictures = false;
  auto* transfer_cmd = app.add_subcommand(
      "transfer", "segment a patient, match it to the atlas and transfer the atlas labels");
  transfer_args.add(transfer_cmd);
  transfer_cmd->add_option("--atlas", transfer_atlas,
                           "atlas folder (default: the Colin27/AAL atlas scripts/setup builds)");
  transfer_cmd->add_flag("--no-pictures", transfer_no_pictures, "do not render qc/ pictures");
  double transfer_ribbon_mm = transfer::PaintOptions{}.ribbon_mm;
  transfer_cmd->add_option("--ribbon-mm", transfer_ribbon_mm,
                           "paint cortical labels up to this far from the white surface, mm (default " +
                               std::to_string(transfer_ribbon_mm).substr(0, 3) + ")");
  double transfer_reverse_weight = matching::DeformationOptions{}.reverse_weight;
  transfer_cmd->add_option(
      "--reverse-pairs", transfer_reverse_weight,
      "weight of dense pairs from the atlas to the patient as well (default 0.2; 0: off)");
  bool transfer_no_sulcus_pairs = false;
  transfer_cmd->add_flag(
      "--no-sulcus-pairs", transfer_no_sulcus_pairs,
      "pair concave vertices by class alone, not with the atlas sulcus their sulcus matched");

  CohortArgs cohort_args;
  auto* cohort_cmd = app.add_subcommand(
      "cohort", "transfer over a BIDS dataset or a TSV list, locally or on Slurm, with group tables");
  cohort_cmd->add_option("INPUT", cohort_args.input,
                         "BIDS dataset folder, or TSV with columns subject_id and path");
  cohort_cmd->add_option("-o,--output", cohort_args.out, "output folder (BIDS derivatives)");
  cohort_cmd->add_option("--collect", cohort_args.collect,
                         "only build OUT/group/ from the subjects done so far (after a Slurm run)");
  cohort_cmd
      ->add_option("--participant-label", cohort_args.participants,
                   "subjects to run (01 or sub-01), default all")
      ->delimiter(',');
  cohort_cmd->add_option("--atlas", cohort_args.atlas, "atlas folder (default: the Colin27/AAL atlas)");
  cohort_cmd->add_option("--engine", cohort_args.engine, "local (default) or slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  cohort_cmd->add_option("--jobs", cohort_args.jobs, "local worker processes (default: one per core)");
  cohort_cmd->add_option("--threads", cohort_args.threads, "threads per worker (default: cores / jobs)");
  cohort_cmd->add_flag("--force", cohort_args.force, "redo subjects that are already complete");
  cohort_cmd->add_flag("--no-pictures", cohort_args.no_pictures, "do not render qc/ pictures");
  cohort_cmd->add_option("--surface", cohort_args.surface, "white (default) or pial")
      ->check(CLI::IsMember({"white", "pial"}));
  cohort_cmd->add_option("--smooth-sigma", cohort_args.smooth_sigma,
                         "Gaussian sigma in mm (default 3x3x3 discrete)");
  cohort_cmd->add_flag("--no-smooth", cohort_args.no_smooth, "do not smooth the volumes");
  cohort_cmd
      ->add_option("--skull-strip", cohort_args.skull_strip, "auto (default), yes (heads) or no (stripped)")
      ->check(CLI::IsMember({"auto", "yes", "no"}));
  cohort_cmd->add_flag("--no-bias-correction", cohort_args.no_bias_correction,
                       "do not correct the bias field (N4)");
  cohort_cmd->add_flag("--label-unfit", cohort_args.force_unfit,
                       "label images that do not look like whole-brain T1s too (marked in run.json)");
  cohort_cmd->add_option("--levels", cohort_args.levels,
                         "vertex percentages of the levels (default 100,50,20,8)");
  cohort_cmd->add_option("--slurm-partition", cohort_args.slurm.partition,
                         "partition (default: the cluster's)");
  cohort_cmd->add_option("--slurm-time", cohort_args.slurm.time, "time limit per subject (default 01:00:00)");
  cohort_cmd->add_option("--slurm-mem", cohort_args.slurm.mem, "memory per subject (default 4G)");
  cohort_cmd->add_option("--slurm-cpus", cohort_args.slurm.cpus,
                         "CPUs (and threads) per subject (default 1)");
  cohort_cmd->add_option("--slurm-throttle", cohort_args.slurm.throttle,
                         "at most this many subjects at once (sbatch --array=...%K; default no limit)");
  cohort_cmd
      ->add_option("--sbatch-arg", cohort_args.slurm.sbatch_args,
                   "extra sbatch option, repeatable, e.g. --sbatch-arg=--qos=long")
      ->allow_extra_args(false);
  cohort_cmd->add_flag("--wait", cohort_args.slurm.wait,
                       "wait for the Slurm array, then build the group tables");
  cohort_cmd->add_flag("--dry-run", cohort_args.slurm.dry_run, "only write OUT/code/cohort.sbatch");

  std::string task_out;
  std::size_t task_index = 0;
  int task_threads = 1;
  bool task_force = false;
  auto* task_cmd = app.add_subcommand("cohort-task", "one subject of a cohort (run by the cohort engines)");
  task_cmd->group("");  // internal: not listed in --help
  task_cmd->add_option("OUT", task_out, "cohort output folder")->required();
  task_cmd->add_option("INDEX", task_index, "subject index in OUT/code/cohort.json")->required();
  task_cmd->add_option("--threads", task_threads, "threads");
  task_cmd->add_flag("--force", task_force, "redo a complete subject");

  std::vector<std::string> reversed(args.rbegin(), args.rend());
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (*surface) return surface_command(surface_args, surface_iso, levels, joined(args));
    if (*check) return isovalue_check_command(check_args, check_iso);
    if (*brainmask_cmd) return brainmask_command(brainmask_args, joined(args));
    if (*phantom_cmd) return phantom_command(phantom_options, phantom_out, phantom_spacing);
    if (*atlas_build)
      return atlas_build_command(atlas_t1, atlas_labels, atlas_lut, atlas_out, atlas_levels,
                                 atlas_volume_labels, joined(args));
    if (*transfer_cmd)
      return transfer_command(transfer_args, transfer_atlas, transfer_no_pictures, transfer_ribbon_mm,
                              transfer_reverse_weight, transfer_no_sulcus_pairs, joined(args));
    if (*cohort_cmd) return cohort_command(cohort_args, joined(args));
    if (*task_cmd) return cohort::run_task(task_out, task_index, task_threads, task_force);
    if (*compare) return compare_command(compare_a, compare_b, compare_out, compare_levels, joined(args));
    if (*segment) {
      segment_options.pictures = !no_pictures;
      return segment_command(segment_args, segment_iso, segment_levels, segment_options, joined(args));
    }
  } catch (const InvalidInputError& e) {
    std::fprintf(stderr, "brainmatch: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "brainmatch: error: %s\n", e.what());
    return 1;
  }
  return 1;
}

}  // namespace brainmatch::app
