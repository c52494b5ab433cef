// logs/CITATION.md of a cohort output: a methods paragraph for the run's options, and the
// references it cites.
#include <cstdio>
#include <sstream>
#include <string>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/version.h"
#include "brainmatch/hierarchy/hierarchy.h"

namespace brainmatch::cohort {

namespace {

std::string percent_list(const std::vector<double>& levels) {
  std::vector<double> l = levels;
  if (l.empty()) {
    for (double f : hierarchy::HierarchyOptions{}.fractions) l.push_back(100.0 * f);
  }
  std::string s;
  for (std::size_t i = 0; i < l.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g %%", l[i]);
    s += (i == 0 ? "" : i + 1 == l.size() ? " and " : ", ") + std::string(buf);
  }
  return s;
}

}  // namespace

std::string methods_markdown(const Plan& p) {
  const CohortOptions& o = p.options;
  std::ostringstream m;
  const std::size_t n = p.subjects.size();
  m << "# Methods\n\n"
    << "Written by brainmatch " << version() << " for this run; edit it to fit your paper. The "
    << "options are those of `code/cohort.json`.\n\n"
    << "Cortical labels were transferred onto " << n << " T1-weighted image" << (n == 1 ? "" : "s")
    << " with brainmatch " << version() << ", which implements the hierarchical curvature "
    << "segmentation of Vivodtzev et al. (2003). ";
  if (o.skull_strip == "no") {
    m << "The images were taken as skull-stripped brains; each brain was the foreground above "
         "the background level estimated from the image. ";
  } else {
    m << (o.skull_strip == "yes" ? "Every image was taken as a head. "
                                 : "Whether an image was a head or an already skull-stripped brain was "
                                   "decided from the image (the dark layer of skull under its surface and its "
                                   "size; `run.json` records the evidence). ")
      << "The brain of a head was extracted by registering the Colin27 head template (Holmes et "
         "al., 1998) onto it (affine, Mattes mutual information; ITK, McCormick et al., 2014), "
         "carrying the template's brain mask across and refining its border with the image's "
         "own tissue classes; a stripped brain was the foreground above the background level "
         "estimated from the image. ";
  }
  if (o.bias_correction) m << "The bias field was corrected inside the brain mask with N4 (Tustison et al., 2010). ";
  if (o.smooth) {
    if (o.smooth_sigma_mm > 0) {
      m << "The volume was smoothed with a Gaussian of sigma " << o.smooth_sigma_mm << " mm. ";
    } else {
      m << "The volume was smoothed with a 3x3x3 discrete Gaussian. ";
    }
  }
  m << "The " << (o.surface == volume::SurfaceKind::kWhite ? "grey/white (white)" : "CSF/grey (pial)")
    << " surface was extracted by marching cubes (Lorensen and Cline, 1987) at an isovalue chosen "
       "from the tissue intensities by Otsu's method (Otsu, 1979), keeping its largest connected "
       "component. A multiresolution hierarchy (levels of "
    << percent_list(o.levels)
    << " of the vertices) was built by edge collapses with Hoppe's consistency checks (Hoppe, "
       "1996); each vertex was classified by the signs of its discrete mean curvature and angle "
       "deficit (Meyer et al., 2003), and the sulci were segmented at each level, the coarser "
       "levels constraining the finer ones, and described by sulcus graphs (Vivodtzev et al., "
       "2003). ";
  const std::size_t atlases = o.atlases.size();
  if (atlases == 1) {
    m << "One atlas (`" << o.atlases.front().filename().string() << "`) was";
  } else {
    m << atlases << " atlases were";
  }
  m << " aligned to each subject's surface, " << (atlases == 1 ? "its" : "their")
    << " sulcus graphs matched from coarse to fine, and a smooth non-rigid map fitted with "
       "Ceres Solver (Agarwal et al.) along the matched sulci; the atlas labels were carried "
       "onto the subject's surface and into its cortical ribbon";
  if (atlases > 1) {
    m << (o.fusion == "weighted"
              ? " and fused per vertex by a vote weighted by each atlas's local fit after its "
                "deformation (locally weighted voting; see Wang et al., 2013)"
              : " and fused per vertex by majority vote");
  }
  m << ".\n\n"
    << "## References\n\n"
    << "- Agarwal S., Mierle K., and the Ceres Solver Team. Ceres Solver. http://ceres-solver.org\n"
    << "- Holmes C. J., Hoge R., Collins L., Woods R., Toga A. W., Evans A. C. (1998). Enhancement of "
       "MR images using registration for signal averaging. J Comput Assist Tomogr 22(2):324-333.\n"
    << "- Hoppe H. (1996). Progressive meshes. Proc. SIGGRAPH 96, 99-108.\n"
    << "- Lorensen W. E., Cline H. E. (1987). Marching cubes: a high resolution 3D surface "
       "construction algorithm. Computer Graphics (SIGGRAPH 87) 21(4):163-169.\n"
    << "- McCormick M., Liu X., Jomier J., Marion C., Ibanez L. (2014). ITK: enabling reproducible "
       "research and open science. Front Neuroinform 8:13.\n"
    << "- Meyer M., Desbrun M., Schroeder P., Barr A. H. (2003). Discrete differential-geometry "
       "operators for triangulated 2-manifolds. Visualization and Mathematics III, 35-57.\n"
    << "- Otsu N. (1979). A threshold selection method from gray-level histograms. IEEE Trans Syst "
       "Man Cybern 9(1):62-66.\n";
  if (o.bias_correction)
    m << "- Tustison N. J., Avants B. B., Cook P. A., Zheng Y., Egan A., Yushkevich P. A., Gee J. C. "
         "(2010). N4ITK: improved N3 bias correction. IEEE Trans Med Imaging 29(6):1310-1320.\n";
  m << "- Vivodtzev F., Linsen L., Bonneau G.-P., Hamann B., Joy K. I., Olshausen B. A. (2003). "
       "Hierarchical isosurface segmentation based on discrete curvature. Joint Eurographics - "
       "IEEE TCVG Symposium on Visualization (VisSym 2003), The Eurographics Association.\n";
  if (atlases > 1 && o.fusion == "weighted")
    m << "- Wang H., Suh J. W., Das S. R., Pluta J. B., Craige C., Yushkevich P. A. (2013). "
         "Multi-atlas segmentation with joint label fusion. IEEE Trans Pattern Anal Mach Intell "
         "35(3):611-623.\n";
  m << "\nCite brainmatch itself as its `CITATION.cff` says. Cite the atlases you used as their "
       "own documentation asks (the default atlas: Colin27, Holmes et al., 1998, with the AAL "
       "labels, Tzourio-Mazoyer et al., 2002, NeuroImage 15(1):273-289).\n";
  return m.str();
}

}  // namespace brainmatch::cohort
