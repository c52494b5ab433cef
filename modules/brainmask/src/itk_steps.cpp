// ITK's affine registration and N4 bias-field correction on working grids.
#include "itk_steps.h"

#include <itkAffineTransform.h>
#include <itkBSplineControlPointImageFilter.h>
#include <itkImage.h>
#include <itkImageRegistrationMethodv4.h>
#include <itkMattesMutualInformationImageToImageMetricv4.h>
#include <itkMultiThreaderBase.h>
#include <itkN4BiasFieldCorrectionImageFilter.h>
#include <itkRegistrationParameterScalesFromPhysicalShift.h>
#include <itkRegularStepGradientDescentOptimizerv4.h>

#include <cmath>

#include "brainmatch/core/error.h"

namespace brainmatch::brainmask::detail {

namespace {

// One ITK thread and work unit: with two, N4's B-spline fitting gave different fields from run
// to run (1e-6 relative, a phantom head; its partial sums are merged in thread order), and so
// did the affine registration (1e-12 relative in the matrix, Colin27 head, and no faster:
// 0.77-1.03 s against 0.88 s); the bytes must not depend on the run, the machine or --threads.
// Not reproduced for N4 later (2026-12-25: 26 fits of OASIS-02 with two work units on 10 and
// 6 mm grids, also two runs at once, gave the same bytes; ITK 5.2's fitter merges its partial
// sums in work-unit order), but two were no faster either: the transfer 6.11 -> 6.12 s, the
// other core being busy while N4 fits.
constexpr itk::ThreadIdType kWorkUnits = 1;
using Image = itk::Image<float, 3>;
using MaskImage = itk::Image<unsigned char, 3>;

template <typename T, typename ImageT>
typename ImageT::Pointer to_itk(const volume::VolumeGeometry& g, const std::vector<T>& voxels) {
  auto img = ImageT::New();
  typename ImageT::RegionType region;
  typename ImageT::SizeType size;
  for (int a = 0; a < 3; ++a) size[a] = static_cast<itk::SizeValueType>(g.size[a]);
  region.SetSize(size);
  img->SetRegions(region);
  typename ImageT::SpacingType spacing;
  typename ImageT::PointType origin;
  for (int a = 0; a < 3; ++a) {
    spacing[a] = g.voxel_to_ras(a, a);
    origin[a] = g.voxel_to_ras(a, 3);
  }
  img->SetSpacing(spacing);
  img->SetOrigin(origin);
  img->Allocate();
  std::copy(voxels.begin(), voxels.end(), img->GetBufferPointer());
  return img;
}

void check_axis_aligned(const volume::VolumeGeometry& g) {
  const Eigen::Matrix3d m = g.voxel_to_ras.topLeftCorner<3, 3>();
  if (!(m - Eigen::Matrix3d(m.diagonal().asDiagonal())).isZero(1e-9) || (m.diagonal().array() <= 0).any())
    throw InvalidInputError("internal: ITK steps need an axis-aligned RAS working grid");
}

}  // namespace

static void fix_itk_threads() {
  // Filters ITK creates internally (N4's B-spline fitter) take the global default.
  itk::MultiThreaderBase::SetGlobalDefaultNumberOfThreads(kWorkUnits);
}

AffineFit register_affine(const volume::Volume& fixed, const volume::Volume& moving,
                          const Eigen::Matrix4d& initial) {
  fix_itk_threads();
  check_axis_aligned(fixed.geometry);
  check_axis_aligned(moving.geometry);
  using Transform = itk::AffineTransform<double, 3>;
  using Metric = itk::MattesMutualInformationImageToImageMetricv4<Image, Image>;
  using Optimizer = itk::RegularStepGradientDescentOptimizerv4<double>;
  using Registration = itk::ImageRegistrationMethodv4<Image, Image, Transform>;
  using Scales = itk::RegistrationParameterScalesFromPhysicalShift<Metric>;

  auto f = to_itk<float, Image>(fixed.geometry, fixed.voxels);
  auto m = to_itk<float, Image>(moving.geometry, moving.voxels);

  auto transform = Transform::New();
  Transform::MatrixType matrix;
  Transform::OutputVectorType offset;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) matrix(r, c) = initial(r, c);
    offset[r] = initial(r, 3);
  }
  transform->SetMatrix(matrix);
  transform->SetOffset(offset);
  // Rotate and scale about the centre of the fixed grid (better conditioned than the origin).
  Transform::InputPointType centre;
  const Eigen::Vector3d c =
      fixed.geometry.to_world(0.5 * Eigen::Vector3d(fixed.geometry.size[0] - 1, fixed.geometry.size[1] - 1,
                                                    fixed.geometry.size[2] - 1));
  for (int a = 0; a < 3; ++a) centre[a] = c[a];
  transform->SetCenter(centre);  // keeps the map, recomputes the translation

  auto metric = Metric::New();
  metric->SetNumberOfHistogramBins(32);
  metric->SetMaximumNumberOfWorkUnits(kWorkUnits);
  auto optimizer = Optimizer::New();
  optimizer->SetLearningRate(1.0);
  optimizer->SetMinimumStepLength(1e-3);
  optimizer->SetRelaxationFactor(0.5);
  optimizer->SetNumberOfIterations(120);
  optimizer->SetGradientMagnitudeTolerance(1e-6);
  optimizer->SetNumberOfWorkUnits(kWorkUnits);
  auto scales = Scales::New();
  scales->SetMetric(metric);
  scales->SetTransformForward(true);
  optimizer->SetScalesEstimator(scales);
  optimizer->SetDoEstimateLearningRateOnce(true);

  auto reg = Registration::New();
  reg->SetFixedImage(f);
  reg->SetMovingImage(m);
  reg->SetMetric(metric);
  reg->SetOptimizer(optimizer);
  reg->SetInitialTransform(transform);
  reg->InPlaceOn();
  reg->SetNumberOfWorkUnits(kWorkUnits);
  Registration::ShrinkFactorsArrayType shrink(2);
  shrink[0] = 2;
  shrink[1] = 1;
  Registration::SmoothingSigmasArrayType sigmas(2);
  sigmas[0] = 4.0;
  sigmas[1] = 2.0;
  reg->SetNumberOfLevels(2);
  reg->SetShrinkFactorsPerLevel(shrink);
  reg->SetSmoothingSigmasPerLevel(sigmas);
  reg->SetSmoothingSigmasAreSpecifiedInPhysicalUnits(true);
  reg->SetMetricSamplingStrategy(Registration::MetricSamplingStrategyEnum::REGULAR);
  // 10 % of the 3 mm grid (about 25 k points for a head): 25 % gave the same masks (Colin27's
  // head, Dice 0.9698 both; moved, 0.9740 / 0.9741) in 1.3-1.6 times the time.
  reg->SetMetricSamplingPercentage(0.10);
  reg->MetricSamplingReinitializeSeed(20030501);
  int iterations = 0;
  try {
    reg->Update();
    iterations = static_cast<int>(optimizer->GetCurrentIteration());
  } catch (const itk::ExceptionObject& e) {
    throw SolverError(std::string("template registration failed: ") + e.GetDescription());
  }
  const Transform* out = reg->GetTransformOutput()->Get();
  AffineFit fit;
  for (int r = 0; r < 3; ++r) {
    for (int cc = 0; cc < 3; ++cc) fit.fixed_to_moving(r, cc) = out->GetMatrix()(r, cc);
    fit.fixed_to_moving(r, 3) = out->GetOffset()[r];
  }
  fit.metric = optimizer->GetValue();
  fit.iterations = iterations;
  return fit;
}

volume::Volume n4_log_field(const volume::Volume& image, const std::vector<std::uint8_t>& mask) {
  check_axis_aligned(image.geometry);
  fix_itk_threads();
  using N4 = itk::N4BiasFieldCorrectionImageFilter<Image, MaskImage, Image>;
  auto img = to_itk<float, Image>(image.geometry, image.voxels);
  auto msk = to_itk<std::uint8_t, MaskImage>(image.geometry, mask);
  auto n4 = N4::New();
  n4->SetInput(img);
  n4->SetMaskImage(msk);
  n4->SetMaskLabel(1);
  // Three fitting levels (4, 8 and 16 control points a side): two left +-7 % of a planted
  // field on Colin27, four fit a +-10 % field to Colin27's own anatomy.
  n4->SetNumberOfFittingLevels(3);
  N4::VariableSizeArrayType iterations(3);
  iterations[0] = 50;
  iterations[1] = 50;
  iterations[2] = 30;
  n4->SetMaximumNumberOfIterations(iterations);
  // Every iteration runs: with ITK's usual 1e-3 threshold N4 stopped after a few and found a
  // third of a planted field (Colin27, +-7 % over the brain; 1e-6 leaves +-1.6 % of it).
  n4->SetConvergenceThreshold(1e-6f);
  n4->SetNumberOfWorkUnits(kWorkUnits);
  try {
    n4->Update();
  } catch (const itk::ExceptionObject& e) {
    throw SolverError(std::string("bias-field correction (N4) failed: ") + e.GetDescription());
  }
  using Lattice = N4::BiasFieldControlPointLatticeType;
  using Reconstruct = itk::BSplineControlPointImageFilter<Lattice, itk::Image<itk::Vector<float, 1>, 3>>;
  auto rec = Reconstruct::New();
  rec->SetInput(n4->GetLogBiasFieldControlPointLattice());
  rec->SetSplineOrder(n4->GetSplineOrder());
  rec->SetSize(img->GetLargestPossibleRegion().GetSize());
  rec->SetOrigin(img->GetOrigin());
  rec->SetSpacing(img->GetSpacing());
  rec->SetDirection(img->GetDirection());
  rec->SetNumberOfWorkUnits(kWorkUnits);
  rec->Update();
  volume::Volume log_field;
  log_field.geometry = image.geometry;
  log_field.voxels.resize(image.voxels.size());
  const auto* p = rec->GetOutput()->GetBufferPointer();
  for (std::size_t q = 0; q < log_field.voxels.size(); ++q) log_field.voxels[q] = p[q][0];
  return log_field;
}

}  // namespace brainmatch::brainmask::detail
