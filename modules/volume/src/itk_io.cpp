// Everything that is not NIfTI is read through ITK: DICOM series (GDCM), NRRD, MetaImage,
// MINC and the other ImageIO formats. ITK's physical frame is LPS; brainmatch's is RAS.
#include "itk_io.h"

#include <itkDiscreteGaussianImageFilter.h>
#include <itkGDCMImageIO.h>
#include <itkGDCMImageIOFactory.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageIOFactory.h>
#include <itkImageSeriesReader.h>
#include <itkMINCImageIOFactory.h>
#include <itkMetaImageIOFactory.h>
#include <itkNiftiImageIOFactory.h>
#include <itkNrrdImageIOFactory.h>

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>

#include "brainmatch/core/error.h"

namespace brainmatch::volume::detail {

namespace fs = std::filesystem;

namespace {

using Image3 = itk::Image<float, 3>;
using Image4 = itk::Image<float, 4>;

// ITK, GDCM, MetaIO and libminc print warnings and errors straight to stderr (3-12 lines of
// "WARNING: In ...", "MetaImage: M_Read: ..." before our own line). Their failures reach us as
// exceptions, which become the one line naming the file, so their printing is silenced while
// they run: stderr points at /dev/null for the scope (reading runs before the threads that
// print progress start).
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int null = ::open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) ::dup2(null, 2);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, 2);
      ::close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw InvalidInputError(path.string() + ": " + what);
}

std::string first_line(const std::string& s) {
  std::string out = s.substr(0, s.find('\n'));
  const auto p = out.find_last_not_of(" \r\t");
  return p == std::string::npos ? out : out.substr(0, p + 1);
}

// Voxel to world, converted from ITK's LPS to RAS (NIfTI, GIFTI): the first two world
// axes are negated.
template <typename ImageT>
std::array<double, 16> voxel_to_ras(const ImageT* image) {
  std::array<double, 16> m{};
  for (int r = 0; r < 3; ++r) {
    const double flip = r < 2 ? -1.0 : 1.0;
    for (int c = 0; c < 3; ++c) m[4 * r + c] = flip * image->GetDirection()(r, c) * image->GetSpacing()[c];
    m[4 * r + 3] = flip * image->GetOrigin()[r];
  }
  m[15] = 1.0;
  return m;
}

void check_budget(const fs::path& path, const std::array<long long, 3>& size, long long volumes,
                  const RawReadOptions& options) {
  const double gb = static_cast<double>(size[0]) * static_cast<double>(size[1]) *
                    static_cast<double>(size[2]) * static_cast<double>(volumes) * 4.0 /
                    (1024.0 * 1024.0 * 1024.0);
  if (gb > options.max_memory_gb) {
    fail(path, "image of " + std::to_string(size[0]) + "x" + std::to_string(size[1]) + "x" +
                   std::to_string(size[2]) + " voxels needs " + std::to_string(gb) +
                   " GB, over the memory budget of " + std::to_string(options.max_memory_gb) +
                   " GB; raise --max-memory-gb or crop the image");
  }
}

// ITK finds ImageIO classes through its object factory, and nothing registers them unless
// the build uses UseITK.cmake's generated register manager: register the formats we read.
void register_io_factories() {
  static const bool registered = [] {
    itk::NrrdImageIOFactory::RegisterOneFactory();
    itk::MetaImageIOFactory::RegisterOneFactory();
    itk::MINCImageIOFactory::RegisterOneFactory();
    itk::GDCMImageIOFactory::RegisterOneFactory();
    itk::NiftiImageIOFactory::RegisterOneFactory();
    return true;
  }();
  (void)registered;
}

}  // namespace

std::vector<RawSeries> dicom_series_in(const fs::path& folder) {
  std::vector<RawSeries> out;
  const QuietStderr quiet;
  try {
    auto names = itk::GDCMSeriesFileNames::New();
    names->SetUseSeriesDetails(false);  // identifiers are the plain SeriesInstanceUID (0020|000e)
    names->SetDirectory(folder.string());
    for (const auto& uid : names->GetSeriesUIDs()) {
      RawSeries s;
      s.uid = uid;
      s.files = static_cast<int>(names->GetFileNames(uid).size());
      out.push_back(s);
    }
  } catch (const itk::ExceptionObject& e) {
    fail(folder, "cannot scan the folder for DICOM files (" + first_line(e.GetDescription()) + ")");
  }
  return out;
}

RawVolume read_dicom_series(const fs::path& folder, const RawReadOptions& options) {
  const auto series = dicom_series_in(folder);
  if (series.empty()) {
    fail(folder, "is a folder without DICOM images; pass a DICOM series folder or an image file");
  }
  const RawSeries* chosen = nullptr;
  if (!options.series_uid.empty()) {
    for (const auto& s : series) {
      if (s.uid == options.series_uid) chosen = &s;
    }
    if (chosen == nullptr) {
      std::string list;
      for (const auto& s : series) list += (list.empty() ? "" : ", ") + s.uid;
      fail(folder, "holds no series " + options.series_uid + "; available: " + list);
    }
  } else if (series.size() > 1) {
    std::string list;
    for (const auto& s : series) {
      list += (list.empty() ? "" : ", ") + s.uid + " (" + std::to_string(s.files) + " files)";
    }
    fail(folder, "holds " + std::to_string(series.size()) + " DICOM series: " + list +
                     "; choose one with --series UID");
  } else {
    chosen = &series.front();
  }
  auto names = itk::GDCMSeriesFileNames::New();
  names->SetUseSeriesDetails(false);  // identifiers are the plain SeriesInstanceUID (0020|000e)
  std::vector<std::string> files;
  {
    const QuietStderr quiet;
    names->SetDirectory(folder.string());
    files = names->GetFileNames(chosen->uid);
  }
  if (files.size() < 2) {
    fail(folder, "DICOM series " + chosen->uid + " has a single slice (2-D); brainmatch needs a 3-D volume");
  }
  auto reader = itk::ImageSeriesReader<Image3>::New();
  reader->SetImageIO(itk::GDCMImageIO::New());
  reader->SetFileNames(files);
  try {
    const QuietStderr quiet;
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    fail(folder, "cannot read DICOM series " + chosen->uid + " (" + first_line(e.GetDescription()) + ")");
  }
  Image3* image = reader->GetOutput();
  RawVolume v;
  const auto region = image->GetLargestPossibleRegion().GetSize();
  v.size = {static_cast<int>(region[0]), static_cast<int>(region[1]), static_cast<int>(region[2])};
  check_budget(folder,
               {static_cast<long long>(region[0]), static_cast<long long>(region[1]),
                static_cast<long long>(region[2])},
               1, options);
  v.voxel_to_ras = voxel_to_ras(image);
  v.voxels.assign(image->GetBufferPointer(), image->GetBufferPointer() + region[0] * region[1] * region[2]);
  v.format = "dicom";
  v.series_uid = chosen->uid;
  return v;
}

namespace {

bool is_minc(const fs::path& path) { return path.extension() == ".mnc" || path.extension() == ".MNC"; }

// libminc, given a file that is neither of its containers, tries to expand it as compressed
// data into a temporary file (TMPDIR/minc-XXXXXX) that it leaves behind: such a file is refused
// here, from its first bytes, before ITK sees it.
void check_minc_container(const fs::path& path) {
  if (!is_minc(path)) return;
  std::ifstream in(path, std::ios::binary);
  char head[8] = {};
  in.read(head, sizeof head);
  const bool netcdf = in.gcount() >= 4 && std::memcmp(head, "CDF", 3) == 0 && (head[3] == 1 || head[3] == 2);
  const bool hdf5 = in.gcount() == 8 && std::memcmp(head, "\x89HDF\r\n\x1a\n", 8) == 0;
  if (!netcdf && !hdf5)
    fail(path, "is not a MINC file (neither a MINC-1 netCDF nor a MINC-2 HDF5 container); convert it to NIfTI");
}

// libminc expands a file it cannot open directly into TMPDIR/minc-XXXXXX and leaves that file
// behind when the expansion fails (a damaged MINC-2 file does): a MINC read runs with a TMPDIR
// of its own, removed afterwards. (setenv: the read runs before other threads look at the
// environment.)
class PrivateTmpdir {
 public:
  PrivateTmpdir() {
    const char* old = std::getenv("TMPDIR");
    if (old != nullptr) old_ = old;
    std::string pattern = (old_.empty() ? std::string("/tmp") : old_) + "/brainmatch-minc-XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) return;
    dir_ = pattern;
    ::setenv("TMPDIR", dir_.c_str(), 1);
  }
  ~PrivateTmpdir() {
    if (dir_.empty()) return;
    if (old_.empty()) {
      ::unsetenv("TMPDIR");
    } else {
      ::setenv("TMPDIR", old_.c_str(), 1);
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  PrivateTmpdir(const PrivateTmpdir&) = delete;
  PrivateTmpdir& operator=(const PrivateTmpdir&) = delete;

 private:
  std::string old_, dir_;
};

}  // namespace

RawVolume read_with_itk(const fs::path& path, const RawReadOptions& options) {
  register_io_factories();
  check_minc_container(path);
  std::optional<PrivateTmpdir> minc_tmp;
  if (is_minc(path)) minc_tmp.emplace();
  itk::ImageIOBase::Pointer io;
  const QuietStderr quiet;  // for the whole read: every ImageIO may print
  try {
    io = itk::ImageIOFactory::CreateImageIO(path.c_str(), itk::ImageIOFactory::IOFileModeEnum::ReadMode);
  } catch (const itk::ExceptionObject&) {
    io = nullptr;
  }
  if (io.IsNull()) {
    fail(path,
         "is not an image brainmatch can read; use NIfTI (.nii/.nii.gz), a DICOM folder, NRRD, MetaImage or "
         "MINC");
  }
  io->SetFileName(path.string());
  try {
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    fail(path,
         "cannot read the image header (" + first_line(e.GetDescription()) + "); the file may be corrupt");
  }
  if (io->GetNumberOfComponents() != 1) {
    fail(path, "has " + std::to_string(io->GetNumberOfComponents()) +
                   " components per voxel; brainmatch needs a scalar (grey-level) image");
  }
  const unsigned ndim = io->GetNumberOfDimensions();
  std::array<long long, 4> size{1, 1, 1, 1};
  for (unsigned i = 0; i < ndim && i < 4; ++i) size[i] = static_cast<long long>(io->GetDimensions(i));
  long long volumes = 1;
  for (unsigned i = 3; i < ndim; ++i) volumes *= static_cast<long long>(io->GetDimensions(i));
  if (ndim < 3 || size[2] <= 1) {
    fail(path, "is a 2-D image (" + std::to_string(size[0]) + "x" + std::to_string(size[1]) +
                   "); brainmatch needs a 3-D volume");
  }
  if (ndim > 4) fail(path, "has " + std::to_string(ndim) + " dimensions; brainmatch reads 3-D or 4-D images");
  for (unsigned i = 0; i < 3; ++i) {
    const double s = io->GetSpacing(i);
    if (!(s > 0) || !std::isfinite(s)) {
      fail(path, "voxel spacing along axis " + std::to_string(i) + " is " + std::to_string(s) +
                     ", not positive; fix the header");
    }
  }
  if (volumes > 1 && options.volume_index < 0) {
    fail(path, "holds " + std::to_string(volumes) + " volumes (4-D); choose one with --volume N (0-based)");
  }
  if (volumes == 1 && options.volume_index > 0) {
    fail(path, "--volume " + std::to_string(options.volume_index) +
                   " is out of range: the file holds one 3-D volume; leave --volume out");
  }
  if (volumes > 1 && options.volume_index >= volumes) {
    fail(path, "--volume " + std::to_string(options.volume_index) + " is out of range: the file holds " +
                   std::to_string(volumes) + " volumes");
  }
  check_budget(path, {size[0], size[1], size[2]}, volumes, options);

  auto reader = itk::ImageFileReader<Image4>::New();
  reader->SetFileName(path.string());
  reader->SetImageIO(io);
  try {
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    fail(path, "cannot read the voxel data (" + first_line(e.GetDescription()) +
                   "); the file may be truncated or corrupt");
  }
  Image4* image = reader->GetOutput();
  RawVolume v;
  v.size = {static_cast<int>(size[0]), static_cast<int>(size[1]), static_cast<int>(size[2])};
  v.voxel_to_ras = voxel_to_ras(image);
  const std::size_t n = static_cast<std::size_t>(size[0] * size[1] * size[2]);
  const std::size_t pick = volumes > 1 ? static_cast<std::size_t>(options.volume_index) : 0;
  const float* src = image->GetBufferPointer() + pick * n;
  v.voxels.assign(src, src + n);
  v.format = io->GetNameOfClass();
  v.volumes_in_file = static_cast<int>(volumes);
  return v;
}

std::vector<float> itk_discrete_gaussian(const std::vector<float>& voxels, const std::array<int, 3>& size,
                                         const std::array<double, 3>& spacing, double sigma_mm) {
  auto image = Image3::New();
  Image3::SizeType sz;
  for (int i = 0; i < 3; ++i) sz[i] = static_cast<itk::SizeValueType>(size[i]);
  image->SetRegions(Image3::RegionType(sz));
  Image3::SpacingType sp;
  for (int i = 0; i < 3; ++i) sp[i] = spacing[i];
  image->SetSpacing(sp);
  image->Allocate();
  std::memcpy(image->GetBufferPointer(), voxels.data(), voxels.size() * sizeof(float));
  auto filter = itk::DiscreteGaussianImageFilter<Image3, Image3>::New();
  filter->SetInput(image);
  if (sigma_mm == 0.0) {
    filter->SetUseImageSpacing(false);
    filter->SetVariance(1.0);
    filter->SetMaximumKernelWidth(3);
  } else {
    filter->SetUseImageSpacing(true);
    filter->SetVariance(sigma_mm * sigma_mm);
    filter->SetMaximumError(0.01);
    filter->SetMaximumKernelWidth(64);
  }
  try {
    filter->Update();
  } catch (const itk::ExceptionObject& e) {
    throw InvalidInputError("smoothing failed: " + first_line(e.GetDescription()));
  }
  const float* p = filter->GetOutput()->GetBufferPointer();
  return std::vector<float>(p, p + voxels.size());
}

}  // namespace brainmatch::volume::detail
