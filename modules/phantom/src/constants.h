#pragma once
// The phantom's generation constants (documented in README.md) and the names its parts share.
#include <Eigen/Core>
#include <limits>

namespace brainmatch::phantom::detail {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Generation constants (documented in README.md).
constexpr double kShapeAmplitude = 0.07;  // sum of |shape coefficients|
constexpr double kStep = 0.5;             // centre-line point spacing, mm
constexpr double kLengthMin = 20.0;       // centre-line length range, mm (upper end shrinks with K)
constexpr double kLengthMax = 45.0, kLengthMaxFloor = 24.0;
constexpr double kPackingDensity = 0.55;  // share of the usable surface the K stadiums may cover
constexpr double kWidthMaxMm = 9.0;       // widths are 2..6 voxels but never above 9 mm
constexpr double kDepthMin = 3.0, kDepthMax = 15.0;
constexpr double kWidthMinVoxels = 2.0, kWidthMaxVoxels = 6.0;
constexpr double kNearMin = 4.0, kNearMax = 7.0;  // rim gap of neighbours, mm
constexpr double kFarMin = 18.0;                  // rim gap of every other pair, mm
constexpr double kSolidMin = 3.0;                 // least 3-D gap between any two grooves, mm
constexpr double kFissureClearMm = 4.0;           // sulci's rim gap to the fissure's wall
constexpr double kPoleLimit = 0.9;                // |z / a_z| of every centre-line point
constexpr int kRbfCount = 6;
constexpr double kRbfSigma = 30.0;
constexpr double kMaxLipschitz = 0.2;
constexpr int kMaxRestarts = 40;

}  // namespace brainmatch::phantom::detail
