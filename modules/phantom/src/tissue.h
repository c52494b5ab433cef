#pragma once
// Voxelisation's intensity model: tissue intensities from the signed distance to the white
// surface, and the head's layers beyond the brain.
#include <algorithm>

namespace brainmatch::phantom::detail {

struct Tissue {
  double white, grey, csf, grey_mm, csf_mm, ramp;
  double ramp_at(double x) const { return std::clamp(x / ramp + 0.5, 0.0, 1.0); }
  double intensity(double d) const {
    return white + (grey - white) * ramp_at(d) + (csf - grey) * ramp_at(d - grey_mm) +
           (0.0 - csf) * ramp_at(d - grey_mm - csf_mm);
  }
  double outer() const { return grey_mm + csf_mm + 0.5 * ramp; }
};

// The head's layers beyond the brain's CSF (PhantomOptions::head), by body distance.
constexpr double kHeadCsfMm = 2.5, kSkullMm = 6.0, kMuscleMm = 3.0, kFatMm = 3.0;
constexpr double kSkullFraction = 0.1, kFatFraction = 1.3;  // of the white intensity

struct HeadLayers {
  const Tissue& t;
  double skull, fat;
  double start() const { return t.grey_mm + t.csf_mm; }
  double outer() const { return start() + kHeadCsfMm + kSkullMm + kMuscleMm + kFatMm + 0.5 * t.ramp; }
  // Added to Tissue::intensity: keeps the CSF past its end, then skull, muscle, fat, air.
  double added(double d) const {
    const double s0 = start() + kHeadCsfMm, m0 = s0 + kSkullMm, f0 = m0 + kMuscleMm, a0 = f0 + kFatMm;
    return t.csf * t.ramp_at(d - start()) + (skull - t.csf) * t.ramp_at(d - s0) +
           (t.grey - skull) * t.ramp_at(d - m0) + (fat - t.grey) * t.ramp_at(d - f0) +
           (0.0 - fat) * t.ramp_at(d - a0);
  }
};

}  // namespace brainmatch::phantom::detail
