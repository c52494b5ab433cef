#pragma once
//! \file Per-label morphometry of a labelled surface (the columns of FreeSurfer's aparc.stats
//! that brainmatch's surfaces give, plus Mindboggle's sulcal depth).
#include <map>
#include <vector>

namespace brainmatch::morphometry {

//! One label's row. Means and standard deviations are weighted by the vertices' areas.
struct LabelMorphometry {
  long long vertices = 0;         //!< NumVert
  double area_mm2 = 0;            //!< SurfArea: the sum of the vertices' areas
  //! GrayVol: per vertex, area x thickness x (1 + H t + K t^2 / 3), the volume of a shell of
  //! thickness t over a surface of curvatures H, K (Steiner; exact on a sphere), the factor held
  //! to [1/4, 4]. Right for the white surface with the pial one outside it.
  double grey_volume_mm3 = 0;
  double thickness_mean_mm = 0;   //!< ThickAvg
  double thickness_std_mm = 0;    //!< ThickStd
  double mean_curvature = 0;      //!< MeanCurv (1/mm): the area-weighted mean, signed
  double gaussian_curvature = 0;  //!< GausCurv (1/mm^2): the area-weighted mean, signed
  double depth_mean_mm = 0;       //!< mean sulcal depth below the convex hull
  double depth_max_mm = 0;        //!< its largest value
};

//! The rows of every label > 0 in `labels` (one per vertex, as every other array).
std::map<int, LabelMorphometry> label_morphometry(const std::vector<int>& labels, const std::vector<double>& area,
                                                  const std::vector<double>& thickness,
                                                  const std::vector<double>& mean_curvature,
                                                  const std::vector<double>& gaussian_curvature,
                                                  const std::vector<double>& depth);

}  // namespace brainmatch::morphometry
