// The pieces the command files share: list options, the image options, the default atlas.
#include "common.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "brainmatch/core/error.h"
#include "brainmatch/core/output_folder.h"
#include "brainmatch/report/report.h"

namespace brainmatch::app {

namespace {

double parse_number(const std::string& item, const std::string& option, const std::string& example) {
  try {
    std::size_t used = 0;
    const double v = std::stod(item, &used);
    if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
    return v;
  } catch (const std::exception&) {
    throw InvalidInputError(option + ": '" + item + "' is not a finite number (expected e.g. " + example + ")");
  }
}

}  // namespace

CLI::Option* add_number_list(CLI::App* cmd, const std::string& name, std::vector<double>* out,
                             const std::string& help, const std::string& example) {
  // The items are converted here (not by CLI11) so that a bad one is the project's one-line error.
  // The list is split here, not by CLI11's delimiter, which drops empty items ("100,,50").
  return cmd
      ->add_option_function<std::string>(
          name,
          [out, name, example](const std::string& list) {
            out->clear();
            if (list.empty())  // given but empty (--levels ''): not the same as leaving it out
              throw InvalidInputError(name + ": an empty list (expected e.g. " + example +
                                      "; leave the option out for the default)");
            std::size_t begin = 0;
            while (true) {
              const std::size_t comma = list.find(',', begin);
              const std::string item = list.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin);
              if (item.empty())
                throw InvalidInputError(name + ": an empty item in '" + list + "' (expected e.g. " + example + ")");
              out->push_back(parse_number(item, name, example));
              if (comma == std::string::npos) break;
              begin = comma + 1;
            }
          },
          help)
      ->type_name("LIST");
}

CLI::Option* add_levels(CLI::App* cmd, std::vector<double>* out) {
  std::string defaults;
  for (double f : hierarchy::HierarchyOptions{}.fractions) {
    char v[32];
    std::snprintf(v, sizeof(v), "%s%g", defaults.empty() ? "" : ",", 100 * f);
    defaults += v;
  }
  return add_number_list(cmd, "--levels", out, "vertex percentages of the levels", "100,50,20,8")
      ->default_str(defaults);
}

void apply_levels(const std::vector<double>& percentages, hierarchy::HierarchyOptions* h) {
  if (percentages.empty()) return;
  h->fractions.clear();
  for (double p : percentages) h->fractions.push_back(p / 100.0);
}

namespace {

// Whether `dir` holds the output of an earlier brainmatch run (which a new run may replace).
bool is_brainmatch_output(const std::filesystem::path& dir) {
  for (const char* marker : {"run.json", "similarity.json", "isovalues.tsv", "sulci.json", "manifest.json"})
    if (std::filesystem::exists(dir / marker)) return true;
  return false;
}

// Whether `inner` is `outer` or lies inside it (both made absolute and normal).
bool is_within(const std::filesystem::path& inner, const std::filesystem::path& outer) {
  // A path that cannot be resolved (a loop of links) is compared as written; its reader names it.
  const auto resolved = [](const std::filesystem::path& p) {
    std::error_code ec;
    auto r = std::filesystem::weakly_canonical(std::filesystem::absolute(p), ec);
    return ec ? std::filesystem::absolute(p).lexically_normal() : r;
  };
  const auto a = resolved(inner);
  const auto b = resolved(outer);
  auto i = a.begin(), j = b.begin();
  for (; j != b.end() && !j->empty(); ++i, ++j)
    if (i == a.end() || *i != *j) return false;
  return true;
}

}  // namespace

int write_as_unit(const std::string& out, const std::vector<std::filesystem::path>& inputs,
                  const std::function<void(const std::filesystem::path&)>& write) {
  namespace fs = std::filesystem;
  if (out.empty()) throw InvalidInputError("-o: empty output folder name; give a folder");
  pipeline::check_output_folder(out);
  std::error_code ec;
  for (const auto& in : inputs) {
    if (in.empty()) continue;
    if (is_within(out, in) || is_within(in, out))
      throw InvalidInputError(out + ": the output folder " +
                              std::string(is_within(out, in) ? "is or lies inside the input " : "holds the input ") +
                              in.string() + "; choose another -o");
  }
  if (fs::is_directory(out, ec) && !fs::is_empty(out, ec) && !is_brainmatch_output(out))
    throw InvalidInputError(out + ": the folder exists and holds files that are not a brainmatch output; "
                            "choose a new or empty folder for -o (brainmatch replaces its -o as a whole)");
  OutputFolder folder(out);
  write(folder.path());
  folder.commit();
  return 0;
}

namespace {

// $ENV when set, else `relative` in the build folder that holds the executable
// (build/bin/brainmatch -> build/RELATIVE; scripts/setup puts the files there).
std::filesystem::path in_build_folder(const char* env, const std::filesystem::path& relative) {
  if (const char* value = std::getenv(env)) return value;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path("build") / relative : exe.parent_path().parent_path() / relative;
}

}  // namespace

std::filesystem::path default_atlas_dir() { return in_build_folder("BRAINMATCH_ATLAS", "atlas/colin27-aal"); }

std::filesystem::path default_viewer_script() {
  return in_build_folder("BRAINMATCH_NIIVUE", "share/niivue.umd.js");
}

void write_report(const std::filesystem::path& dir) {
  try {
    const auto r = report::write_subject_report(dir, {default_viewer_script()});
    for (const auto& n : r.notes) std::fprintf(stderr, "[brainmatch] report: without %s\n", n.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[brainmatch] warning: no qc/report.html: %s\n", e.what());
  }
}

std::vector<std::filesystem::path> ImageArgs::inputs() const {
  std::vector<std::filesystem::path> in{image};
  if (!brain_mask.empty()) in.emplace_back(brain_mask);
  return in;
}

void ImageArgs::add(CLI::App* cmd) {
  cmd->add_option("IMAGE", image, "T1 image: NIfTI, DICOM series folder, NRRD, MHA, MINC")->required();
  cmd->add_option("-o,--output", out, "output folder")->required();
  cmd->add_option("--volume", volume, "which volume (0-based) of a 4-D image");
  cmd->add_option("--series", series, "which DICOM series (UID) when the folder holds several");
  cmd->add_option("--max-memory-gb", max_memory_gb, "refuse images larger than this")->capture_default_str();
  cmd->add_option("--smooth-sigma", smooth_sigma, "Gaussian sigma in mm (default: 3x3x3 discrete Gaussian)");
  cmd->add_flag("--no-smooth", no_smooth, "do not smooth the volume");
  cmd->add_option("--surface", surface, "white (grey/white boundary) or pial (CSF/grey)")
      ->check(CLI::IsMember({"white", "pial"}))
      ->capture_default_str();
  cmd->add_option("--threads", threads, "worker threads, 0: one per core (outputs do not depend on it)");
  cmd->add_option("--skull-strip", skull_strip,
                  "auto (decide from the image), yes (a head: extract the brain) or no (already "
                  "skull-stripped)")
      ->check(CLI::IsMember({"auto", "yes", "no"}))
      ->capture_default_str();
  cmd->add_option("--brain-mask", brain_mask,
                  "brain mask from elsewhere (any grid, resampled through its header); wins over "
                  "--skull-strip");
  cmd->add_flag("--no-bias-correction", no_bias_correction, "do not correct the bias field (N4)");
  cmd->add_flag("--force", force,
                "go on with an image that does not look like a whole-brain T1 (the run is marked in "
                "run.json)");
}

pipeline::SurfaceOptions ImageArgs::options() const {
  pipeline::SurfaceOptions o;
  o.read.volume_index = volume;
  o.read.series_uid = series;
  o.read.max_memory_gb = max_memory_gb;
  o.smooth.enabled = !no_smooth;
  o.smooth.sigma_mm = smooth_sigma;
  o.isovalue.surface = volume::surface_kind_from_name(surface);
  o.threads = threads;
  o.brainmask.skull_strip = skull_strip == "yes"  ? brainmask::SkullStrip::kYes
                            : skull_strip == "no" ? brainmask::SkullStrip::kNo
                                                  : brainmask::SkullStrip::kAuto;
  o.brainmask.mask_file = brain_mask;
  o.brainmask.bias_correction = !no_bias_correction;
  o.force = force;
  return o;
}

}  // namespace brainmatch::app
