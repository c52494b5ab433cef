// ITK-only translation unit (no brainmatch or Eigen header): see itk_writers.h.
#include "itk_writers.h"

#include <itkGDCMImageIO.h>
#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkImageSeriesWriter.h>
#include <itkMINCImageIO.h>
#include <itkMetaDataObject.h>
#include <itkMetaImageIO.h>
#include <itkNrrdImageIO.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace brainmatch::volume::test {

namespace {

itk::ImageIOBase::Pointer io_for(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".nrrd") return itk::NrrdImageIO::New().GetPointer();
  if (ext == ".mha") return itk::MetaImageIO::New().GetPointer();
  if (ext == ".mnc") return itk::MINCImageIO::New().GetPointer();
  throw std::invalid_argument("write_itk_image: unsupported extension " + ext);
}

template <unsigned D>
void write_image(const std::filesystem::path& path, const ItkImage& in) {
  using Image = itk::Image<float, D>;
  auto image = Image::New();
  typename Image::SizeType size;
  typename Image::SpacingType spacing;
  typename Image::PointType origin;
  typename Image::DirectionType direction;
  direction.SetIdentity();
  for (unsigned d = 0; d < D; ++d) {
    size[d] =
        d < 3 ? static_cast<itk::SizeValueType>(in.size[d]) : static_cast<itk::SizeValueType>(in.volumes);
    spacing[d] = d < 3 ? in.spacing[d] : 1.0;
    origin[d] = d < 3 ? in.origin[d] : 0.0;
  }
  for (unsigned r = 0; r < 3; ++r)
    for (unsigned c = 0; c < 3; ++c) direction(r, c) = in.direction[3 * r + c];
  image->SetRegions(typename Image::RegionType(size));
  image->SetSpacing(spacing);
  image->SetOrigin(origin);
  image->SetDirection(direction);
  image->Allocate();
  if (in.voxels.size() != image->GetLargestPossibleRegion().GetNumberOfPixels()) {
    throw std::invalid_argument("write_itk_image: voxel count does not match the size");
  }
  std::memcpy(image->GetBufferPointer(), in.voxels.data(), in.voxels.size() * sizeof(float));
  auto writer = itk::ImageFileWriter<Image>::New();
  writer->SetFileName(path.string());
  writer->SetImageIO(io_for(path));
  writer->SetInput(image);
  writer->Update();
}

std::string numbers(const std::vector<double>& v) {
  std::string s;
  for (double x : v) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.6f", x);
    s += (s.empty() ? "" : "\\") + std::string(buffer);
  }
  return s;
}

}  // namespace

void write_itk_image(const std::filesystem::path& path, const ItkImage& image) {
  if (image.volumes > 1) {
    write_image<4>(path, image);
  } else {
    write_image<3>(path, image);
  }
}

void write_dicom_series(const std::filesystem::path& folder, const std::string& prefix, const ItkImage& in,
                        const std::string& study_uid, const std::string& series_uid) {
  using Image3 = itk::Image<short, 3>;
  using Image2 = itk::Image<short, 2>;
  auto image = Image3::New();
  Image3::SizeType size;
  Image3::SpacingType spacing;
  Image3::PointType origin;
  Image3::DirectionType direction;
  for (unsigned d = 0; d < 3; ++d) {
    size[d] = static_cast<itk::SizeValueType>(in.size[d]);
    spacing[d] = in.spacing[d];
    origin[d] = in.origin[d];
    for (unsigned c = 0; c < 3; ++c) direction(d, c) = in.direction[3 * d + c];
  }
  image->SetRegions(Image3::RegionType(size));
  image->SetSpacing(spacing);
  image->SetOrigin(origin);
  image->SetDirection(direction);
  image->Allocate();
  short* out = image->GetBufferPointer();
  for (std::size_t i = 0; i < in.voxels.size(); ++i) {
    out[i] = static_cast<short>(std::lround(in.voxels[i]));
  }

  auto io = itk::GDCMImageIO::New();
  io->KeepOriginalUIDOn();
  auto writer = itk::ImageSeriesWriter<Image3, Image2>::New();
  writer->SetInput(image);
  writer->SetImageIO(io);

  std::vector<std::unique_ptr<itk::MetaDataDictionary>> storage;
  itk::ImageSeriesWriter<Image3, Image2>::DictionaryArrayType dictionaries;
  std::vector<std::string> names;
  const std::vector<double> orientation{in.direction[0], in.direction[3], in.direction[6],
                                        in.direction[1], in.direction[4], in.direction[7]};
  for (int k = 0; k < in.size[2]; ++k) {
    auto dict = std::make_unique<itk::MetaDataDictionary>();
    auto set = [&](const char* tag, const std::string& value) {
      itk::EncapsulateMetaData<std::string>(*dict, tag, value);
    };
    std::vector<double> position(3);
    for (int r = 0; r < 3; ++r) position[r] = in.origin[r] + k * in.spacing[2] * in.direction[3 * r + 2];
    set("0008|0016", "1.2.840.10008.5.1.4.1.1.4");  // MR Image Storage
    set("0008|0018", series_uid + "." + std::to_string(k + 1));
    set("0008|0060", "MR");
    set("0008|103e", "brainmatch test series " + prefix);
    set("0010|0010", "Test^Phantom");
    set("0010|0020", "PHANTOM");
    set("0020|000d", study_uid);
    set("0020|000e", series_uid);
    set("0020|0052", study_uid + ".9");
    set("0020|0013", std::to_string(k + 1));
    set("0020|0032", numbers(position));
    set("0020|0037", numbers(orientation));
    set("0028|0030", numbers({in.spacing[1], in.spacing[0]}));
    set("0018|0050", numbers({in.spacing[2]}));
    dictionaries.push_back(dict.get());
    storage.push_back(std::move(dict));
    char name[64];
    std::snprintf(name, sizeof(name), "%03d.dcm", k);
    names.push_back((folder / (prefix + name)).string());
  }
  writer->SetFileNames(names);
  writer->SetMetaDataDictionaryArray(&dictionaries);
  writer->Update();
}

}  // namespace brainmatch::volume::test
