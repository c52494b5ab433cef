#include "brainmatch/pipeline/surface_pipeline.h"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <future>
#include <nlohmann/json.hpp>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/malloc_tuning.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/png.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/core/version.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/morphometry/thickness.h"
#include "brainmatch/render/slices.h"
#include "brainmatch/render/text.h"
#include "brainmatch/report/report.h"
#include "brainmatch/volume/pad.h"
#include "gifti_arrays.h"
#include "run_json.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;

namespace {

// The outline picture of the brain mask over the image as read (with its skull, before N4),
// and the report viewer's copy of that image (when `viewer_t1` is not null).
// Either may be null: the picture is drawn only with pictures on, the viewer's copy always (the
// report is written with or without pictures, and would read the input again without it).
void draw_brain_mask(const volume::Volume& as_read, const volume::Volume& mask, const std::string& title,
                     const std::string& line, std::string* picture, std::string* viewer_t1) {
  constexpr int kZoom = 2;
  if (picture != nullptr) {
    const RgbImage slices = render::with_slice_labels(render::render_contour_check(as_read, mask, 0.5, kZoom),
                                                      as_read.geometry, kZoom);
    *picture = encode_png(render::with_header(slices, title, line));
  }
  if (viewer_t1 != nullptr) *viewer_t1 = report::encode_viewer_t1(as_read, &mask);
}

// Finds the brain, corrects the bias field and masks `image` in place; returns the progress
// line. With `beside` (not null) and two threads or more, the pictures are drawn on a thread
// of their own from the moment the mask is decided, beside N4's single-threaded fit; *beside
// then holds that thread, and nothing after the front end reads the pictures until it is
// waited for. They are the same bytes either way.
std::string front_end(volume::Volume& image, const SurfaceOptions& options, const std::string& subject,
                      brainmask::BrainMask* brain, std::string* picture, std::string* viewer_t1 = nullptr,
                      std::future<void>* beside = nullptr) {
  const std::string title = subject + ": brain mask";
  const auto caption = [](const brainmask::BrainMask& b) {
    char line[160];
    std::snprintf(line, sizeof line, "%s, %.0f ml: the mask's outline (red) over the image as read",
                  b.decision.c_str(), b.brain_ml);
    return std::string(line);
  };
  std::string* const drawn = options.pictures ? picture : nullptr;
  const bool any = drawn != nullptr || viewer_t1 != nullptr;
  const bool early = any && beside != nullptr && worker_count(options.threads) >= 2;
  brainmask::MaskReady on_mask;
  if (early) {
    // The image as read is shared, the mask copied as bits: the 0/1 volume is made on the
    // picture's thread (a fresh 40 MB volume took 0.08 s on the main thread, OASIS-02, most
    // of it the kernel clearing new pages).
    on_mask = [&](const std::shared_ptr<const volume::Volume>& as_read, const brainmask::BrainMask& decided) {
      *beside = std::async(std::launch::async, [as_read, mask = decided.mask, title, text = caption(decided),
                                                drawn, viewer_t1] {
        lower_thread_priority();  // waited for at the surface's end only
        draw_brain_mask(*as_read, brainmask::mask_volume(mask), title, text, drawn, viewer_t1);
      });
    };
  }
  volume::Volume as_read;
  *brain = brainmask::prepare_brain(image, options.brainmask, options.threads, early ? nullptr : &as_read,
                                    on_mask);
  if (any && !early)
    draw_brain_mask(as_read, brainmask::mask_volume(brain->mask), title, caption(*brain), drawn, viewer_t1);
  char ml[32];
  std::snprintf(ml, sizeof ml, "%.0f ml", brain->brain_ml);
  return brain->decision + ", " + ml + "; " + brain->evidence.reason +
         (brain->bias.applied ? "; N4 bias field applied"
                              : "; no bias correction: " + brain->bias.skipped_because);
}

}  // namespace
using nlohmann::json;

BrainMaskJob run_brain_mask(const fs::path& image, const SurfaceOptions& options) {
  options.validate();
  StageTimer timer(options.quiet);
  BrainMaskJob j;
  j.input = image;
  timer.begin("read", false);
  j.image = volume::read_volume(image, options.read, &j.info);
  timer.end();
  timer.begin("brain_mask");
  timer.end(front_end(j.image, options, options.subject.empty() ? subject_label(image) : options.subject, &j.brain,
                      &j.brain_picture_png));
  return j;
}

void SurfaceOptions::validate() const {
  read.validate();
  brainmask.validate();
  smooth.validate();
  isovalue.validate();
  hierarchy.validate();
  if (threads < 0 || threads > 256) throw InvalidInputError("--threads must lie in 0..256 (0: one per core)");
}

std::string subject_label(const fs::path& input) {
  std::string name = input.filename().string();
  for (const char* ext : {".nii.gz", ".nii", ".mha", ".mhd", ".nrrd", ".mnc"})
    if (name.size() > std::strlen(ext) && name.compare(name.size() - std::strlen(ext), std::strlen(ext), ext) == 0) {
      name.resize(name.size() - std::strlen(ext));
      break;
    }
  // BIDS: sub-<label>[_ses-<label>] anywhere in the name.
  if (const auto at = name.find("sub-"); at != std::string::npos && (at == 0 || name[at - 1] == '_')) {
    std::string id = name.substr(at);
    auto end = id.find('_');
    if (end != std::string::npos && id.compare(end + 1, 4, "ses-") == 0) end = id.find('_', end + 1);
    return id.substr(0, end);
  }
  const std::string folder = fs::absolute(input).lexically_normal().parent_path().filename().string();
  return folder.empty() ? name : folder + "/" + name;
}

void check_output_folder(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    throw InvalidInputError(dir.string() + ": the output path exists and is not a folder; choose another -o");
  }
  fs::path probe = dir;
  while (!probe.empty() && !fs::exists(probe, ec)) probe = probe.parent_path();
  if (probe.empty()) probe = ".";
  if (::access(probe.c_str(), W_OK) != 0) {
    throw InvalidInputError(dir.string() + ": the output folder is not writable (" + probe.string() +
                            "); choose another -o");
  }
}

// Share of the voxels above `iso` that the closed surface encloses (its volume over theirs).
double enclosed_share(const mesh::TriangleMesh& surface, const volume::Volume& smoothed, double iso) {
  long long above = 0;
  for (const float v : smoothed.voxels) above += v > iso;
  if (above == 0) return 0;
  const double voxel_mm3 = std::abs(smoothed.geometry.voxel_to_ras.topLeftCorner<3, 3>().determinant());
  return std::abs(mesh::enclosed_volume(surface)) / (static_cast<double>(above) * voxel_mm3);
}

namespace {

// The fewest voxels along an axis of an image that can hold a brain (a 5 mm brain is ~30).
constexpr int kMinImageVoxels = 16;

}  // namespace

// Thickness values at morphometry::kMaxThicknessMm, and the warning when over kMaxCappedShare
// of them are (measured: OASIS 6.6 %, Colin27's head 24 %, a noisy stripped Colin27 whose mask
// kept its CSF 56 %, a head phantom 5.3 %, the stripped phantom 7.4 %).
constexpr double kMaxCappedShare = 0.2;
double thickness_capped_share(const std::vector<double>& t);
std::string thickness_warning(const std::vector<double>& t);

SurfaceResult run_surface(
    const fs::path& image, const SurfaceOptions& options, volume::Volume* smoothed_out,
    volume::Volume* original_out,
    const std::function<void(std::size_t, const hierarchy::HierarchyLevel&)>& on_level) {
  options.validate();
  StageTimer timer(options.quiet);
  SurfaceResult r;
  r.input = image;
  r.subject = options.subject.empty() ? subject_label(image) : options.subject;
  r.prefix = file_prefix(r.subject, image);
  r.surface = options.isovalue.surface;
  r.structure = gifti_structure(options.isovalue.surface);

  timer.hold();
  timer.begin("read", false);
  volume::Volume original = volume::read_volume(image, options.read, &r.info);
  r.geometry = original.geometry;
  // Checked before any work, while the stage lines are held (one line for a refusal).
  const auto& size = original.geometry.size;
  if (*std::min_element(size.begin(), size.end()) < kMinImageVoxels)
    throw InvalidInputError(image.string() + ": " + std::to_string(size[0]) + "x" + std::to_string(size[1]) + "x" +
                            std::to_string(size[2]) + " voxels is too small to hold a brain (brainmatch needs " +
                            std::to_string(kMinImageVoxels) + " or more along each axis)");
  if (options.isovalue.iso) {
    try {
      volume::check_given_isovalue(original, *options.isovalue.iso);
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(image.string() + ": " + e.what());
    }
  }
  timer.end(std::to_string(original.geometry.size[0]) + "x" + std::to_string(original.geometry.size[1]) +
            "x" + std::to_string(original.geometry.size[2]) + " voxels, world from " +
            r.info.world_transform);

  // Silent until checked, so that a refused image gets exactly one line.
  timer.begin("brain_mask", false);
  std::future<void> brain_pictures;  // declared after r: waited for before r goes, also on a throw
  const std::string brain_line = front_end(original, options, r.subject, &r.brain, &r.brain_picture_png,
                                           &r.viewer_t1_js, &brain_pictures);
  if (const std::string problem = brainmask::labelling_problem(r.brain); !problem.empty()) {
    if (options.refuse_unlabelable && !options.force)
      throw InvalidInputError(image.string() + ": " + problem +
                              "; brainmatch labels whole-brain T1-weighted images (--force goes on anyway)");
    r.warnings.push_back(problem);
    if (!options.quiet)
      std::fprintf(stderr, "[brainmatch] warning: %s: %s\n", image.c_str(), problem.c_str());
  }
  timer.end(brain_line);

  // The mid-sagittal plane, from the image inside the brain. With two threads or more it is
  // searched (single-threaded) beside the surface's stages and its stage is the wait for it;
  // the plane does not depend on that. An error of its own is reported first either way.
  const bool plane_beside = worker_count(options.threads) >= 2;
  const auto find_plane = [&image](const volume::Volume& brain) {
    try {
      return hemisphere::find_midsagittal_plane(brain);
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(image.string() + ": " + e.what());
    }
  };
  const auto plane_line = [&r] {
    char line[160];
    std::snprintf(line, sizeof line, "tilt %.1f deg, offset %.1f mm, symmetry %.3f", r.midsagittal.tilt_deg,
                  r.midsagittal.plane.offset, r.midsagittal.correlation);
    return std::string(line);
  };
  std::future<hemisphere::MidSagittalPlane> plane;  // valid while searched beside
  {
    const volume::Volume mask = brainmask::mask_volume(r.brain.mask);
    volume::Volume brain = original;
    for (std::size_t q = 0; q < brain.voxels.size(); ++q)
      if (mask.voxels[q] <= 0.5f) brain.voxels[q] = 0.0f;
    if (plane_beside) {
      plane = std::async(std::launch::async, [find_plane, brain = std::move(brain)] { return find_plane(brain); });
    } else {
      timer.begin("midsagittal_plane");
      r.midsagittal = find_plane(brain);
      timer.end(plane_line());
    }
  }
  try {
    timer.begin("smooth");
    volume::Volume smoothed = volume::smooth(original, options.smooth);
    timer.end();

    timer.begin("isovalue");
    try {
      r.isovalue = volume::choose_isovalue(original, smoothed, options.isovalue);
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(image.string() + ": " + e.what());  // which image had no isovalue
    }
    if (options.pictures) {
      // The paper's Fig. 4 check: the smoothed image's contour at the isovalue over the image.
      constexpr int kZoom = 2;
      const RgbImage slices = render::with_slice_labels(
          render::render_contour_check(original, smoothed, r.isovalue.iso, kZoom), original.geometry, kZoom);
      char line[200];
      std::snprintf(line, sizeof line,
                    "isovalue %.2f (%s): the isosurface's cross-section (red) over the image", r.isovalue.iso,
                    r.isovalue.method.c_str());
      r.isovalue_picture_png =
          encode_png(render::with_header(slices, r.subject + ": isovalue (Fig. 4 check)", line));
    }
    timer.end("iso " + std::to_string(r.isovalue.iso) + " (" + r.isovalue.method + ")");
    if (original_out) *original_out = std::move(original);
    original = volume::Volume{};  // release memory early

    timer.begin("marching_cubes");
    const auto extract = [&](double iso) {
      return volume::touches_edge(smoothed, iso)
                 ? isosurface::marching_cubes(volume::padded_below(smoothed, iso), iso, options.threads)
                 : isosurface::marching_cubes(smoothed, iso, options.threads);
    };
    mesh::TriangleMesh surface = extract(r.isovalue.iso);
    r.marching_cubes_vertices = surface.vertex_count();
    r.marching_cubes_faces = surface.face_count();
    timer.end(std::to_string(surface.vertex_count()) + " vertices, " + std::to_string(surface.face_count()) +
              " faces");
    if (surface.faces.empty()) {
      throw InvalidInputError(image.string() + ": no surface at isovalue " + std::to_string(r.isovalue.iso) +
                              "; choose an isovalue inside the intensity range with --iso");
    }

    timer.begin("largest_component");
    surface = mesh::keep_largest_component(surface, &r.components);
    timer.end("kept " + std::to_string(surface.face_count()) + " faces; dropped " +
              std::to_string(r.components.dropped_components) + " components, " +
              std::to_string(r.components.dropped_faces) + " faces");
    // The kept surface must hold the tissue above the isovalue: a white matter in pieces (a
    // wrong isovalue, an image that is not a T1) gives a largest piece that holds little of it.
    r.enclosed_share = enclosed_share(surface, smoothed, r.isovalue.iso);
    if (r.enclosed_share < kMinEnclosedShare) {
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "the surface at isovalue %.4g encloses only %.0f %% of the brain's voxels above it (the "
                    "rest is in %d other pieces): the tissue above the isovalue is not one body; check the "
                    "isovalue (brainmatch isovalue-check) and that the image is a T1",
                    r.isovalue.iso, 100 * r.enclosed_share, r.components.dropped_components);
      if (options.refuse_unlabelable && !options.force)
        throw InvalidInputError(image.string() + ": " + buf + " (--force goes on anyway)");
      r.warnings.push_back(buf);
      if (!options.quiet) std::fprintf(stderr, "[brainmatch] warning: %s: %s\n", image.c_str(), buf);
    }
    timer.release();

    // The other boundary, at its own isovalue, and the thickness between the two. With two
    // threads or more and a full-resolution level 0 (the kept surface itself), this runs beside
    // the hierarchy's collapses (single-threaded); the values do not depend on it.
    const bool white_drives = options.isovalue.surface == volume::SurfaceKind::kWhite;
    r.second_isovalue = white_drives ? r.isovalue.pial : r.isovalue.white;
    const auto measure = [&](const mesh::TriangleMesh& level0) {
      r.second_surface = mesh::keep_largest_component(extract(r.second_isovalue));
      r.level0_tree = std::make_shared<const matching::NearestPoints>(level0.vertices);
      r.thickness = morphometry::cortical_thickness(level0, r.second_surface, options.threads, r.level0_tree);
    };
    const bool beside = worker_count(options.threads) >= 2 && !options.hierarchy.fractions.empty() &&
                        options.hierarchy.fractions.front() == 1.0;
    std::future<void> measured;
    if (beside) measured = std::async(std::launch::async, measure, std::cref(surface));

    timer.begin("hierarchy");
    r.hierarchy = hierarchy::build_hierarchy(surface, options.hierarchy, on_level);
    std::string counts;
    for (const auto& l : r.hierarchy.levels)
      counts += (counts.empty() ? "" : ", ") + std::to_string(l.mesh.vertex_count());
    timer.end("levels of " + counts + " vertices");

    if (plane_beside) {
      timer.begin("midsagittal_plane");  // the wait for it
      r.midsagittal = plane.get();
      timer.end(plane_line());
    }

    timer.begin("thickness");  // with `beside`, only the wait for it
    if (beside) {
      measured.get();
    } else {
      measure(r.hierarchy.levels.front().mesh);
    }
    {
      std::vector<double> sorted = r.thickness;
      const auto mid = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
      std::nth_element(sorted.begin(), mid, sorted.end());
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s surface at %.4g: %d vertices; median thickness %.2f mm",
                    white_drives ? "pial" : "white", r.second_isovalue, r.second_surface.vertex_count(),
                    sorted.empty() ? 0.0 : *mid);
      timer.end(buf);
    }
    if (thickness_capped_share(r.thickness) > kMaxCappedShare && !options.quiet)
      std::fprintf(stderr, "[brainmatch] warning: %s: thickness: %s\n", image.c_str(),
                   thickness_warning(r.thickness).c_str());
    if (brain_pictures.valid()) brain_pictures.get();
    r.stage_seconds = timer.stages();
    r.peak_rss_bytes = peak_rss_bytes();
    if (smoothed_out != nullptr) *smoothed_out = std::move(smoothed);
    return r;
  } catch (...) {
    // A failure of the plane's search comes first, as when it ran before the surface.
    if (plane.valid()) plane.get();
    throw;
  }
}

double thickness_capped_share(const std::vector<double>& t) {
  if (t.empty()) return 0.0;
  return static_cast<double>(std::count(t.begin(), t.end(), morphometry::kMaxThicknessMm)) / static_cast<double>(t.size());
}

std::string thickness_warning(const std::vector<double>& t) {
  char buf[300];
  std::snprintf(buf, sizeof buf,
                "%.0f %% of the vertices are at the %.0f mm cap: the second surface probably follows the brain "
                "mask's edge beyond a CSF layer (a stripped image that kept CSF); do not use this run's thickness",
                100 * thickness_capped_share(t), morphometry::kMaxThicknessMm);
  return buf;
}

mesh::GiftiStructure gifti_structure(volume::SurfaceKind surface) {
  mesh::GiftiStructure s;
  s.primary = "Cortex";
  s.secondary = surface == volume::SurfaceKind::kWhite ? "GrayWhite" : "Pial";
  return s;
}

mesh::GiftiFile surface_level_gifti(const mesh::TriangleMesh& mesh, double fraction, std::size_t k,
                                    const fs::path& input, const mesh::GiftiStructure& structure) {
  mesh::GiftiFile g = mesh::surface_to_gifti(mesh, structure);
  g.metadata["generated_by"] = "brainmatch " + version();
  g.metadata["source_image"] = fs::absolute(input).string();
  g.metadata["level"] = std::to_string(k);
  g.metadata["vertex_fraction"] = std::to_string(fraction);
  return g;
}

mesh::GiftiFile surface_level_gifti(const SurfaceResult& r, std::size_t k) {
  const auto& level = r.hierarchy.levels[k];
  return surface_level_gifti(level.mesh, level.fraction, k, r.input, r.structure);
}

mesh::GiftiFile ancestor_map_gifti(const SurfaceResult& r, std::size_t k) {
  return ancestor_map_gifti(r.hierarchy.levels[k], k, r.structure);
}

mesh::GiftiFile ancestor_map_gifti(const hierarchy::HierarchyLevel& level, std::size_t k,
                                   const mesh::GiftiStructure& structure) {
  // Ancestry map: for each level-0 vertex, its representative at this level.
  mesh::GiftiFile a;
  mesh::GiftiArray arr;
  arr.intent = "NIFTI_INTENT_NONE";
  arr.is_float = false;
  arr.rows = static_cast<int>(level.ancestor.size());
  arr.ints.assign(level.ancestor.begin(), level.ancestor.end());
  arr.metadata["Name"] = "representative vertex at level " + std::to_string(k) + " of each level-0 vertex";
  a.arrays.push_back(std::move(arr));
  a.metadata["generated_by"] = "brainmatch " + version();
  mesh::set_structure(a, structure);
  return a;
}

OutputNames output_names(const fs::path& dir, const SurfaceResult& r) {
  return OutputNames{dir, r.prefix, volume::surface_kind_name(r.surface), ""};
}

void write_surface_level(const fs::path& dir, const SurfaceResult& r, std::size_t k) {
  mesh::write_gifti(output_names(dir, r).surface_level(k), surface_level_gifti(r, k));
}

void write_ancestor_map(const fs::path& dir, const SurfaceResult& r, std::size_t k) {
  mesh::write_gifti(output_names(dir, r).ancestor(k), ancestor_map_gifti(r, k));
}

void write_surface_levels(const fs::path& dir, const SurfaceResult& r) {
  for (std::size_t k = 0; k < r.hierarchy.levels.size(); ++k) {
    write_surface_level(dir, r, k);
    write_ancestor_map(dir, r, k);
  }
  write_thickness_files(dir, r);
}

void write_thickness_files(const fs::path& dir, const SurfaceResult& r) {
  if (r.second_surface.faces.empty()) return;  // a result that did not compute it (brainmask)
  mesh::GiftiStructure s = r.structure;
  s.secondary = r.surface == volume::SurfaceKind::kWhite ? "Pial" : "GrayWhite";
  mesh::GiftiFile g = mesh::surface_to_gifti(r.second_surface, s);
  g.metadata["generated_by"] = "brainmatch " + version();
  g.metadata["source_image"] = fs::absolute(r.input).string();
  g.metadata["isovalue"] = std::to_string(r.second_isovalue);
  const OutputNames names = output_names(dir, r);
  mesh::write_gifti(names.second_surface(), g);
  mesh::GiftiFile t;
  t.metadata["generated_by"] = "brainmatch " + version();
  t.arrays.push_back(float_array(r.thickness,
                                 "cortical thickness (mm): symmetric closest-point distance between the white "
                                 "and pial surfaces, capped at 5 mm, per level-0 vertex"));
  mesh::set_structure(t, r.structure);
  mesh::write_gifti(names.thickness(), t);
}

json surface_run_json(const SurfaceResult& r, const SurfaceOptions& o, const std::string& command_line) {
  json j;
  j["brainmatch_version"] = version();
  j["command"] = command_line;
  j["malloc"] = malloc_tuning();
  j["subject"] = r.subject;
  // How the file names are made (output_names.h): what later commands read the folder by.
  j["layout"] = {{"prefix", r.prefix}, {"surface", volume::surface_kind_name(r.surface)}};
  {
    const auto& m = r.midsagittal;
    j["midsagittal_plane"] = {
        {"normal", {m.plane.normal.x(), m.plane.normal.y(), m.plane.normal.z()}},
        {"offset_mm", m.plane.offset},
        {"equation", "normal . x = offset_mm (world RAS mm; the left hemisphere where normal . x < offset_mm)"},
        {"tilt_deg", m.tilt_deg},
        {"symmetry_correlation", m.correlation},
        {"samples", m.samples}};
  }
  j["input"] = {{"path", fs::absolute(r.input).string()},
                {"format", r.info.format},
                {"world_transform", r.info.world_transform},
                {"volumes_in_file", r.info.volumes_in_file},
                {"size", r.geometry.size}};
  if (!r.info.series_uid.empty()) j["input"]["dicom_series_uid"] = r.info.series_uid;
  json affine = json::array();
  for (int i = 0; i < 4; ++i)
    affine.push_back({r.geometry.voxel_to_ras(i, 0), r.geometry.voxel_to_ras(i, 1),
                      r.geometry.voxel_to_ras(i, 2), r.geometry.voxel_to_ras(i, 3)});
  j["input"]["voxel_to_ras"] = affine;
  std::vector<double> percent;
  for (double f : o.hierarchy.fractions) percent.push_back(100.0 * f);
  j["options"] = {{"volume", o.read.volume_index},
                  {"series", o.read.series_uid},
                  {"max_memory_gb", o.read.max_memory_gb},
                  {"smooth", o.smooth.enabled},
                  {"smooth_sigma_mm", o.smooth.sigma_mm},
                  {"smooth_kernel", o.smooth.sigma_mm == 0 ? "3x3x3 discrete Gaussian, variance 1 voxel^2"
                                                           : "discrete Gaussian in mm"},
                  {"surface", volume::surface_kind_name(o.isovalue.surface)},
                  {"iso", o.isovalue.iso ? json(*o.isovalue.iso) : json(nullptr)},
                  {"levels_percent", percent},
                  {"max_normal_change_deg", o.hierarchy.max_normal_change_deg}};
  const auto& iv = r.isovalue;
  const auto& b = r.brain;
  j["brain_mask"] = {
      {"decision", b.decision},
      {"skull_strip", brainmask::skull_strip_name(o.brainmask.skull_strip)},
      {"mask_file",
       o.brainmask.mask_file.empty() ? json(nullptr) : json(fs::absolute(o.brainmask.mask_file).string())},
      {"brain_ml", b.brain_ml},
      {"tissue_ml", b.tissue_ml},
      {"mask", output_names("", r).brain_mask().generic_string()},
      {"evidence",
       {{"background_level", b.evidence.background_level},
        {"foreground_ml", b.evidence.foreground_ml},
        {"foreground_share", b.evidence.foreground_share},
        {"shell_dip", b.evidence.shell_dip},
        {"deep_recovery", b.evidence.deep_recovery},
        {"looks_like_head", b.evidence.looks_like_head},
        {"reason", b.evidence.reason}}},
      {"bias_correction",
       {{"applied", b.bias.applied},
        {"skipped_because", b.bias.skipped_because},
        {"field_p2", b.bias.field_p2},
        {"field_p98", b.bias.field_p98}}}};
  j["brain_mask"]["contrast"] = {{"neighbour_correlation", b.contrast.neighbour_correlation},
                                 {"flat_share", b.contrast.flat_share},
                                 {"distinct_values", b.contrast.distinct_values},
                                 {"edge_to_core", b.contrast.edge_to_core},
                                 {"class_shares", b.contrast.class_shares},
                                 {"problem", b.contrast.problem}};
  if (b.registration.ran)
    j["brain_mask"]["registration"] = {{"template", fs::absolute(o.brainmask.template_head).string()},
                                       {"mattes_mi", b.registration.metric},
                                       {"iterations", b.registration.iterations},
                                       {"scale", b.registration.scale},
                                       {"patient_to_template_affine", b.registration.affine},
                                       {"prior_ml", b.registration.prior_ml},
                                       {"dice_refined_vs_prior", b.registration.dice_with_prior}};
  for (const auto& [name, s] : b.stage_seconds) j["brain_mask"]["timings_seconds"][name] = s;
  j["warnings"] = r.warnings;
  j["options"]["force"] = o.force;
  j["options"]["skull_strip"] = brainmask::skull_strip_name(o.brainmask.skull_strip);
  j["options"]["bias_correction"] = o.brainmask.bias_correction;
  j["isovalue"] = {{"value", iv.iso},           {"method", iv.method},
                   {"white", iv.white},         {"pial", iv.pial},
                   {"csf_class", iv.csf_class}, {"otsu2", iv.otsu2}, {"tissue_floor", iv.tissue_floor},
                   {"otsu3", iv.otsu3},         {"otsu3_fractions", iv.fractions3},
                   {"grey_mean", iv.grey_mean}, {"brain_voxels", iv.brain_voxels},
                   {"csf_layer", iv.csf_layer}, {"csf_mean", iv.csf_mean},
                   {"tissue_grey_mean", iv.tissue_grey_mean}};
  if (!r.second_surface.faces.empty()) {
    std::vector<double> t = r.thickness;
    std::sort(t.begin(), t.end());
    const auto at = [&](double q) { return t.empty() ? 0.0 : t[static_cast<std::size_t>(q * static_cast<double>(t.size() - 1))]; };
    j["thickness"] = {{"second_surface", r.surface == volume::SurfaceKind::kWhite ? "pial" : "white"},
                      {"second_isovalue", r.second_isovalue},
                      {"second_surface_vertices", r.second_surface.vertex_count()},
                      {"median_mm", at(0.5)}, {"p5_mm", at(0.05)}, {"p95_mm", at(0.95)},
                      {"capped_share", thickness_capped_share(r.thickness)}};
    if (thickness_capped_share(r.thickness) > kMaxCappedShare) j["thickness"]["warning"] = thickness_warning(r.thickness);
  }
  j["counts"] = {{"marching_cubes_vertices", r.marching_cubes_vertices},
                 {"marching_cubes_faces", r.marching_cubes_faces},
                 {"components", r.components.components},
                 {"dropped_components", r.components.dropped_components},
                 {"dropped_faces", r.components.dropped_faces},
                 {"dropped_vertices", r.components.dropped_vertices},
                 {"enclosed_share_above_isovalue", r.enclosed_share},
                 {"collapses", r.hierarchy.stats.collapses},
                 {"rejected_topology", r.hierarchy.stats.rejected_topology},
                 {"rejected_flip", r.hierarchy.stats.rejected_flip},
                 {"rejected_degenerate", r.hierarchy.stats.rejected_degenerate}};
  json levels = json::array();
  const OutputNames names = output_names("", r);  // paths relative to the folder
  for (std::size_t k = 0; k < r.hierarchy.levels.size(); ++k) {
    const auto& l = r.hierarchy.levels[k];
    levels.push_back({{"level", k},
                      {"vertex_fraction_requested", l.fraction},
                      {"vertices", l.mesh.vertex_count()},
                      {"faces", l.mesh.face_count()},
                      {"surface", names.surface_level(k).generic_string()},
                      {"ancestor_map", names.ancestor(k).generic_string()}});
  }
  j["levels"] = levels;
  json stages = json::object();
  double total = 0;
  for (const auto& [name, s] : r.stage_seconds) {
    stages[name] = s;
    total += s;
  }
  j["timings_seconds"] = stages;
  j["timings_seconds"]["total"] = total;
  j["peak_rss_bytes"] = r.peak_rss_bytes;
  return j;
}

void write_brain_mask_outputs(const fs::path& dir, const SurfaceResult& r) {
  volume::write_nifti(output_names(dir, r).brain_mask(), brainmask::mask_volume(r.brain.mask),
                      volume::NiftiType::kUint8);
  const json sidecar = {{"Type", "Brain"},
                        {"Description", "brain mask of brainmatch's front end (" + r.brain.decision +
                                            "), on the grid of the input T1; 1 inside the brain"}};
  write_file_atomically(output_names(dir, r).anat("_desc-brain_mask.json"), sidecar.dump(2) + "\n");
  if (!r.brain_picture_png.empty()) write_file_atomically(dir / "qc" / "brainmask.png", r.brain_picture_png);
  if (!r.isovalue_picture_png.empty()) write_file_atomically(dir / "qc" / "isovalue.png", r.isovalue_picture_png);
  if (!r.viewer_t1_js.empty()) write_file_atomically(dir / "qc" / "report-t1.js", r.viewer_t1_js);
}

void write_brain_mask_job(const fs::path& dir, const BrainMaskJob& job, const SurfaceOptions& o,
                          const std::string& command_line) {
  SurfaceResult r;
  r.input = job.input;
  r.info = job.info;
  r.geometry = job.image.geometry;
  r.brain = job.brain;
  r.brain_picture_png = job.brain_picture_png;
  r.subject = o.subject.empty() ? subject_label(job.input) : o.subject;
  r.prefix = file_prefix(r.subject, job.input);
  r.surface = o.isovalue.surface;
  r.structure = gifti_structure(o.isovalue.surface);
  r.peak_rss_bytes = peak_rss_bytes();
  json j = surface_run_json(r, o, command_line);
  for (const char* key : {"isovalue", "counts", "levels"}) j.erase(key);
  volume::write_nifti(output_names(dir, r).brain_image(), job.image, volume::NiftiType::kFloat32);
  write_brain_mask_outputs(dir, r);
  write_file_atomically(dir / "run.json", j.dump(2) + "\n");
}

void write_surface_outputs(const fs::path& dir, const SurfaceResult& r, const SurfaceOptions& o,
                           const std::string& command_line) {
  write_surface_levels(dir, r);
  write_brain_mask_outputs(dir, r);
  write_file_atomically(dir / "run.json", surface_run_json(r, o, command_line).dump(2) + "\n");
}

}  // namespace brainmatch::pipeline
