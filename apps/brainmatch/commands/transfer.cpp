// `brainmatch transfer`: segment a patient, match it to the atlas, transfer the atlas labels.
#include <cmath>
#include <cstdio>
#include <memory>

#include "brainmatch/core/error.h"
#include "brainmatch/pipeline/transfer_pipeline.h"
#include "common.h"

namespace brainmatch::app {

Command add_transfer(CLI::App& app, const std::string& command_line) {
  struct Args {
    ImageArgs image;
    std::vector<std::string> atlases;
    std::string atlas_list;
    std::string fusion = "weighted";
    bool no_pictures = false;
    double ribbon_mm = transfer::PaintOptions{}.ribbon_mm;
    double volume_reach_mm = transfer::PaintOptions{}.volume_reach_mm;
    double volume_fill_mm = transfer::PaintOptions{}.volume_fill_mm;
    bool fill_anywhere = false;
    double reverse_weight = matching::DeformationOptions{}.reverse_weight;
    bool no_sulcus_pairs = false;
    bool close_surface_offset = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("transfer",
                                 "segment a patient, match it to the atlas and transfer the atlas labels");
  a->image.add(cmd);
  cmd->add_option("--atlas", a->atlases,
                  "atlas folder; repeat for several atlases, whose labels are fused (default: the Colin27/AAL "
                  "atlas scripts/setup builds)");
  cmd->add_option("--atlas-list", a->atlas_list, "a text file naming atlas folders, one a line (with or instead of --atlas)");
  cmd->add_option("--fusion", a->fusion,
                  "how several atlases' labels are fused: weighted (each atlas's vote weighted by its local fit "
                  "to the patient) or majority")
      ->check(CLI::IsMember({"weighted", "majority"}))
      ->capture_default_str();
  cmd->add_flag("--no-pictures", a->no_pictures, "do not render qc/ pictures");
  cmd->add_option("--ribbon-mm", a->ribbon_mm,
                  "paint cortical labels up to this far from the white surface, mm")
      ->capture_default_str();
  cmd->add_option(
         "--volume-reach-mm", a->volume_reach_mm,
         "labels carried through the map (a volume atlas's, such as AAL) reach up to this far beyond the "
         "brain, where the atlas labels them (0: the brain's voxels only), mm")
      ->capture_default_str();
  cmd->add_option(
         "--volume-fill-mm", a->volume_fill_mm,
         "a volume atlas (such as AAL) leaves unlabelled what it does not label through the map; the "
         "cortical ribbon keeps its surface label only within this of an atlas label (the map's "
         "error), mm")
      ->capture_default_str();
  cmd->add_flag(
      "--fill-anywhere", a->fill_anywhere,
      "with a volume atlas, keep the ribbon's label within --volume-fill-mm of an atlas label even where "
      "the atlas's tissue at the map's image is the patient's (default: the atlas's choice not to label "
      "that tissue stands there)");
  cmd->add_option("--reverse-pairs", a->reverse_weight,
                  "weight of dense pairs from the atlas to the patient as well (0: off)")
      ->capture_default_str();
  cmd->add_flag("--no-sulcus-pairs", a->no_sulcus_pairs,
                "pair concave vertices by class alone, not with the atlas sulcus their sulcus matched");
  cmd->add_flag("--close-surface-offset", a->close_surface_offset,
                "let the map close the patient and atlas surfaces' common offset along the normals (default: kept "
                "as one fitted offset; where an isovalue puts a surface is not anatomy)");
  return {cmd, [a, command_line] {
            pipeline::TransferOptions o;
            o.sulcus_pairs = !a->no_sulcus_pairs;
            o.deformation.keep_surface_offset = !a->close_surface_offset;
            if (!(a->ribbon_mm > 0)) throw InvalidInputError("--ribbon-mm must be positive (millimetres)");
            o.paint.ribbon_mm = a->ribbon_mm;
            if (!(a->volume_reach_mm >= 0))
              throw InvalidInputError("--volume-reach-mm must be 0 or more (millimetres)");
            o.paint.volume_reach_mm = a->volume_reach_mm;
            if (!(a->volume_fill_mm >= 0) || !std::isfinite(a->volume_fill_mm))
              throw InvalidInputError("--volume-fill-mm must be 0 or more (millimetres)");
            o.paint.volume_fill_mm = a->volume_fill_mm;
            o.paint.fill_anywhere = a->fill_anywhere;
            if (!(a->reverse_weight >= 0))
              throw InvalidInputError("--reverse-pairs must be a non-negative weight");
            o.deformation.reverse_weight = a->reverse_weight;
            o.segment.surface = a->image.options();
            o.segment.surface.refuse_unlabelable = true;
            o.segment.pictures = !a->no_pictures;
            o.segment.validate();
            const std::string& out = a->image.out;
            o.fusion.method =
                a->fusion == "majority" ? transfer::FusionMethod::kMajority : transfer::FusionMethod::kWeighted;
            std::vector<std::filesystem::path> dirs(a->atlases.begin(), a->atlases.end());
            if (!a->atlas_list.empty()) {
              for (const auto& d : pipeline::read_atlas_list(a->atlas_list)) dirs.push_back(d);
            }
            if (dirs.empty()) dirs.push_back(default_atlas_dir());
            std::vector<std::filesystem::path> inputs = a->image.inputs();
            inputs.insert(inputs.end(), dirs.begin(), dirs.end());
            std::size_t matched = 0, sulci = 0;
            std::string dseg, surface_labels;
            write_as_unit(out, inputs, [&](const std::filesystem::path& dir) {
              std::vector<pipeline::Atlas> atlases;
              const auto r = pipeline::run_transfer(a->image.image, dirs, o, &atlases, dir);
              pipeline::write_transfer_outputs(dir, r, atlases, o, command_line);
              write_report(dir);
              matched = r.atlases[0].levels.back().matches.size();
              sulci = r.patient.segmentation.levels.back().nodes.size();
              const OutputNames names = pipeline::output_names(out, r.patient.surface);
              dseg = names.dseg(atlases.front().label_set, "nii.gz").string();
              surface_labels = names.surface_labels(atlases.front().label_set).filename().string();
            });
            std::fprintf(stderr,
                         "[brainmatch] transfer: %zu of %zu coarse patient sulci matched; labels in "
                         "%s (+ .tsv, .json), surface labels %s beside it, tables *_stats.tsv and "
                         "*_morph.tsv; open %s/qc/report.html\n",
                         matched, sulci, dseg.c_str(), surface_labels.c_str(), out.c_str());
            return 0;
          }};
}

}  // namespace brainmatch::app
