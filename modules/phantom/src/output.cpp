// Ground-truth output: t1, labels, brain mask, white surface and sulci.json of a phantom.
#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/volume/io.h"
#include "detail.h"
#include "tissue.h"

namespace brainmatch::phantom::detail {

using nlohmann::json;

namespace {

json v3(const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json polyline(const std::vector<Vector3d>& pts) {
  json a = json::array();
  for (const auto& p : pts) a.push_back(v3(p));
  return a;
}

json matrix_rows(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (int i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    a.push_back(row);
  }
  return a;
}

json deformation_json(const DeformationParams& d) {
  json rbf = json::array();
  for (std::size_t i = 0; i < d.rbf_centres.size(); ++i) {
    rbf.push_back({{"centre", v3(d.rbf_centres[i])}, {"weight", v3(d.rbf_weights[i])}});
  }
  return {{"model",
           "x = R (p - c) + c + t + sum_i w_i exp(-|p - c_i|^2 / (2 sigma^2)); p: template mm, "
           "x: world RAS mm of t1.nii.gz"},
          {"inverse",
           "p <- c + R^T (x - t - c - sum_i w_i exp(-|p - c_i|^2 / (2 sigma^2))), "
           "fixed point from p = c + R^T (x - t - c) (a contraction: lipschitz < 1)"},
          {"rotation", matrix_rows(d.rotation)},
          {"rotation_centre", v3(d.rotation_centre)},
          {"translation", v3(d.translation)},
          {"sigma_mm", d.sigma_mm},
          {"rbf", rbf},
          {"rigid_max_mm", d.rigid_max_mm},
          {"nonlinear_max_mm", d.nonlinear_max_mm},
          {"lipschitz", d.lipschitz}};
}

json options_json(const PhantomOptions& o) {
  return {{"seed", o.seed},
          {"sulci", o.sulci},
          {"voxel_mm", o.voxel_mm},
          {"spacing", v3(o.grid_spacing())},
          {"oblique_deg", o.oblique_deg},
          {"oblique_axis", v3(Vector3d(1, 2, 3).normalized())},
          {"mirrored", o.mirrored},
          {"noise", o.noise},
          {"noise_background", o.noise_background},
          {"head", o.head},
          {"hemispheres", o.hemispheres},
          {"bias", o.bias},
          {"deform_mm", o.deform_mm},
          {"semi_axes_mm", v3(o.semi_axes_mm)},
          {"grey_mm", o.grey_mm},
          {"csf_mm", o.csf_mm}};
}

}  // namespace

}  // namespace brainmatch::phantom::detail

namespace brainmatch::phantom {

using namespace detail;

void write_phantom(const std::filesystem::path& dir, const Phantom& phantom, const PhantomOptions& options) {
  const Phantom& ph = phantom;
  const PhantomOptions& o = options;
  volume::write_nifti(dir / "t1.nii.gz", ph.t1, volume::NiftiType::kFloat32);
  volume::write_nifti(dir / "labels.nii.gz", ph.labels, volume::NiftiType::kInt16);
  volume::write_nifti(dir / "brainmask.nii.gz", ph.brain_mask, volume::NiftiType::kUint8);
  mesh::GiftiFile surf = mesh::surface_to_gifti(ph.white_surface, {"Cortex", "GrayWhite"});
  surf.metadata["description"] =
      "brainmatch phantom: noise-free white surface (marching cubes at (white+grey)/2)";
  mesh::write_gifti(dir / "white.surf.gii", surf);

  const json deformation = deformation_json(ph.deformation);
  json dj = deformation;
  dj["format"] = "brainmatch-phantom-deformation";
  dj["version"] = 1;
  write_file_atomically(dir / "deformation.json", dj.dump(2) + "\n");

  json sulci = json::array();
  for (const auto& s : ph.sulci) {
    sulci.push_back({{"id", s.id},
                     {"width_mm", s.width_mm},
                     {"depth_mm", s.depth_mm},
                     {"length_mm", s.length_mm},
                     {"branch_length_mm", s.branch_length_mm},
                     {"centroid", v3(s.centroid)},
                     {"area_mm2", s.area_mm2},
                     {"basin_centroid", v3(s.basin_centroid)},
                     {"basin_area_mm2", s.basin_area_mm2},
                     {"neighbours", s.neighbours},
                     {"neighbour_gap_mm", s.neighbour_gap_mm},
                     {"label_voxels", s.label_voxels},
                     {"centre_line", polyline(s.centre_line)},
                     {"branch", polyline(s.branch)},
                     {"branch_junction", s.branch_junction},
                     {"centre_line_template", polyline(s.centre_line_template)},
                     {"branch_template", polyline(s.branch_template)},
                     {"centre_line_normal_template", polyline(s.centre_line_normal_template)},
                     {"branch_normal_template", polyline(s.branch_normal_template)},
                     {"centre_line_depth_mm", s.centre_line_depth_mm},
                     {"branch_depth_mm", s.branch_depth_mm}});
  }
  json j;
  j["format"] = "brainmatch-phantom-sulci";
  j["version"] = 1;
  j["brainmatch_version"] = version();
  j["frame"] =
      "centre_line, branch, centroid: world RAS mm of t1.nii.gz; *_template: template frame "
      "(world = deformation(template))";
  j["seed"] = o.seed;
  j["options"] = options_json(o);
  j["intensities"] = {{"white", ph.white_intensity},
                      {"grey", ph.grey_intensity},
                      {"csf", ph.csf_intensity},
                      {"background", 0.0}};
  j["tissue"] = {{"grey_mm", o.grey_mm}, {"csf_mm", o.csf_mm}, {"ramp_mm", o.voxel_mm}};
  if (o.head)
    j["head"] = {{"csf_mm", kHeadCsfMm},
                 {"skull_mm", kSkullMm},
                 {"muscle_mm", kMuscleMm},
                 {"fat_mm", kFatMm},
                 {"skull_intensity", kSkullFraction * o.white_intensity},
                 {"muscle_intensity", o.grey_intensity},
                 {"fat_intensity", kFatFraction * o.white_intensity},
                 {"noise", "Rician, sigma = noise x white, background included"}};
  if (o.hemispheres)
    j["hemispheres"] = {
        {"midsagittal_plane_template", "x = 0 (the left hemisphere at x < 0)"},
        {"fissure", "CSF-filled, the white surfaces grey_mm + max(csf_mm, voxel_mm) from the plane, open in front of and "
                    "behind |y| = 0.45 a_y and above z = -0.2 a_z; a bridge below, in the middle"},
        {"fissure_white_half_gap_mm", o.grey_mm + std::max(o.csf_mm, o.voxel_mm)}};
  j["brain_mask"] = "brainmask.nii.gz: body distance below grey_mm (the pial envelope)";
  j["body"] = {{"model",
                "r(u) = (1 + sum_m shape[m] M_m(u)) / |u / a|, M = (x, y, z, xy, yz, zx, x^2 - y^2, "
                "(3 z^2 - 1)/2, 3 sqrt(3) xyz)"},
               {"semi_axes_mm", v3(ph.body.semi_axes_mm)},
               {"shape", ph.body.shape}};
  j["bias"] = {{"model",
                "b(x) = 1 + amplitude clamp(sum_m c_m M_m((x - centre) / scale), -1, 1), "
                "M = (x, y, z, xy, yz, zx)"},
               {"amplitude", ph.bias.amplitude},
               {"coefficients", ph.bias.coefficients},
               {"centre", v3(ph.bias.centre)},
               {"scale", v3(ph.bias.scale)}};
  j["deformation"] = deformation;
  j["grid"] = {{"size", ph.t1.geometry.size}, {"voxel_to_ras", matrix_rows(ph.t1.geometry.voxel_to_ras)}};
  j["placement_restarts"] = ph.placement_restarts;
  j["sulci"] = sulci;
  write_file_atomically(dir / "sulci.json", j.dump(2) + "\n");
}

}  // namespace brainmatch::phantom
