// `brainmatch phantom`: a synthetic brain-like T1 with planted sulci and its ground truth.
#include "brainmatch/phantom/phantom.h"

#include <cstdio>
#include <memory>

#include "brainmatch/core/error.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "common.h"

namespace brainmatch::app {

Command add_phantom(CLI::App& app) {
  struct Args {
    phantom::PhantomOptions options;
    std::string out;
    std::vector<double> spacing;
    long long seed = 1;  // signed, so that -1 is refused (CLI11 wraps it into an unsigned)
  };
  auto a = std::make_shared<Args>();
  auto& options = a->options;
  auto* cmd = app.add_subcommand("phantom", "synthetic brain-like T1 with planted sulci and ground truth");
  cmd->add_option("-o,--output", a->out, "output folder")->required();
  cmd->add_option("--seed", a->seed, "random seed, 0 or more (same seed, same bytes)")->capture_default_str();
  cmd->add_option("--sulci", options.sulci, "number of planted sulci, 6..30")->capture_default_str();
  cmd->add_option("--voxel-mm", options.voxel_mm, "isotropic voxel size in mm")->capture_default_str();
  add_number_list(cmd, "--spacing", &a->spacing, "anisotropic voxel size x,y,z in mm (overrides --voxel-mm)",
                  "80,90,100");
  cmd->add_option("--oblique-deg", options.oblique_deg, "rotate the voxel grid (degrees)");
  cmd->add_flag("--mirrored", options.mirrored, "negative-determinant voxel-to-world map");
  cmd->add_option("--noise", options.noise, "Gaussian noise sigma, fraction of white")->capture_default_str();
  cmd->add_option("--bias", options.bias, "bias field amplitude, e.g. 0.1 for +-10 %")->capture_default_str();
  cmd->add_flag("--hemispheres", options.hemispheres,
                "two hemispheres: a CSF-filled interhemispheric fissure on the mid-sagittal plane, joined below "
                "by a bridge");
  cmd->add_flag("--head", options.head,
                "grow a head: CSF, skull, muscle and fat shells; Rician noise everywhere");
  cmd->add_option("--deform-mm", options.deform_mm,
                  "known smooth deformation (rigid + nonlinear), largest displacement in mm");
  return {cmd, [a] {
            phantom::PhantomOptions o = a->options;
            if (a->seed < 0) throw InvalidInputError("--seed must be 0 or more (got " + std::to_string(a->seed) + ")");
            o.seed = static_cast<std::uint64_t>(a->seed);
            if (!a->spacing.empty()) {
              const auto& v = a->spacing;
              if (v.size() != 3)
                throw InvalidInputError("--spacing takes three voxel sizes in mm, e.g. 1.2,1.5,1.8");
              o.spacing = Eigen::Vector3d(v[0], v[1], v[2]);
            }
            o.validate();
            std::size_t sulci = 0;
            write_as_unit(a->out, {}, [&](const std::filesystem::path& dir) {
              const auto p = phantom::make_phantom(o);
              phantom::write_phantom(dir, p, o);
              sulci = p.sulci.size();
            });
            std::fprintf(stderr,
                         "[brainmatch] phantom with %zu planted sulci written to %s/ (t1.nii.gz, "
                         "labels.nii.gz, sulci.json, deformation.json)\n",
                         sulci, a->out.c_str());
            return 0;
          }};
}

}  // namespace brainmatch::app
