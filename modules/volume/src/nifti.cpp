// NIfTI-1 and NIfTI-2 reading and writing.
//
// brainmatch reads NIfTI itself rather than through ITK for three reasons: the world
// transform must follow nibabel's precedence exactly (sform when its code is set, else
// qform, else pixdim), a sheared sform must survive (ITK keeps only an orthonormal
// direction), and truncated or corrupt gzip streams must be detected (zlib reports them).
#include "nifti.h"

#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/deflate.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"

namespace brainmatch::volume::detail {

namespace {

namespace fs = std::filesystem;

constexpr int kNifti1HeaderSize = 348;
constexpr int kNifti2HeaderSize = 540;

// NIfTI datatype codes.
enum : int {
  kDtUint8 = 2,
  kDtInt16 = 4,
  kDtInt32 = 8,
  kDtFloat32 = 16,
  kDtFloat64 = 64,
  kDtInt8 = 256,
  kDtUint16 = 512,
  kDtUint32 = 768,
  kDtInt64 = 1024,
  kDtUint64 = 1280,
};

int bytes_per_voxel(int datatype) {
  switch (datatype) {
    case kDtUint8:
    case kDtInt8:
      return 1;
    case kDtInt16:
    case kDtUint16:
      return 2;
    case kDtInt32:
    case kDtUint32:
    case kDtFloat32:
      return 4;
    case kDtFloat64:
    case kDtInt64:
    case kDtUint64:
      return 8;
    default:
      return 0;
  }
}

// A .nii or .nii.gz file read front to back through zlib; once the header is known, a gzip file
// (one member or several) may be inflated whole by libdeflate and read from memory
// (inflate_whole).
class GzFile {
 public:
  explicit GzFile(const fs::path& path) : path_(path), file_(::gzopen(path.c_str(), "rb")) {}
  ~GzFile() {
    if (file_ != nullptr) ::gzclose(file_);
  }
  GzFile(const GzFile&) = delete;
  GzFile& operator=(const GzFile&) = delete;
  explicit operator bool() const { return in_memory_ || file_ != nullptr; }
  //! False for a plain (uncompressed) file, which zlib reads through as it is.
  bool compressed() const { return in_memory_ || ::gzdirect(file_) == 0; }
  // Reads up to n bytes; returns the count or -1 on a zlib error.
  long long read(void* buffer, std::size_t n) {
    auto* out = static_cast<char*>(buffer);
    if (in_memory_) {
      const std::size_t take = std::min(n, memory_.size - at_);
      if (take > 0) std::memcpy(out, memory_.data.get() + at_, take);
      at_ += take;
      return static_cast<long long>(take);
    }
    std::size_t done = 0;
    while (done < n) {
      const unsigned chunk = static_cast<unsigned>(std::min<std::size_t>(n - done, 1u << 30));
      const int got = ::gzread(file_, out + done, chunk);
      if (got < 0) return -1;
      if (got == 0) break;
      crc_ = ::crc32(crc_, reinterpret_cast<const Bytef*>(out + done), static_cast<uInt>(got));
      total_ += static_cast<unsigned long long>(got);
      done += static_cast<std::size_t>(got);
    }
    return static_cast<long long>(done);
  }
  bool skip(long long n) {
    if (in_memory_) {
      if (n < 0 || static_cast<unsigned long long>(n) > memory_.size - at_) return false;
      at_ += static_cast<std::size_t>(n);
      return true;
    }
    char buffer[65536];
    while (n > 0) {
      const long long got = read(buffer, static_cast<std::size_t>(std::min<long long>(n, 65536)));
      if (got <= 0) return false;
      n -= got;
    }
    return true;
  }
  std::string error() {
    if (in_memory_) return "unknown error";  // not reached: the whole stream was checked
    int code = 0;
    const char* msg = ::gzerror(file_, &code);
    return msg != nullptr ? msg : "unknown zlib error";
  }
  //! A gzip file (one member, or several one after another) that inflates to at most
  //! `max_total` bytes (the header says how many) is inflated whole by libdeflate, each member's
  //! CRC-32 and length checked, and read from memory from where the stream is (OASIS-02's T1,
  //! 2.2 MB packed: the read stage 0.065-0.078 -> 0.031-0.035 s; zlib's streaming also took a
  //! stream of several members for one cut short). False, and nothing changed, for a plain file
  //! or a stream that is corrupt, cut or longer, which zlib goes on reading and reports on.
  bool inflate_whole(std::size_t max_total) {
    if (in_memory_ || !compressed()) return false;
    std::ifstream raw(path_, std::ios::binary | std::ios::ate);
    if (!raw) return false;
    const std::streamoff size = raw.tellg();
    if (size < 18) return false;
    std::string packed(static_cast<std::size_t>(size), '\0');
    raw.seekg(0);
    if (!raw.read(packed.data(), size)) return false;
    // Deflate inflates at most 1032-fold: a header that claims more than the file can hold
    // reserves no more than it can.
    auto bytes = inflate_gzip(packed.data(), packed.size(), std::min(max_total, 1032 * packed.size() + 1024));
    if (!bytes || bytes->size < total_) return false;
    memory_ = std::move(*bytes);
    at_ = static_cast<std::size_t>(total_);
    in_memory_ = true;
    ::gzclose(file_);
    file_ = nullptr;
    return true;
  }
  //! Frees what inflate_whole() kept, once the reader has copied what it needs.
  void release_memory() {
    memory_ = InflatedBytes{};
    at_ = 0;
  }
  //! After the whole stream was read: whether a gzip file lacks its trailer (CRC-32 and
  //! length of what was read, its last 8 bytes). zlib checks a trailer that is there but
  //! reads a stream cut before it without an error.
  bool trailer_missing() const {
    if (in_memory_) return false;  // libdeflate checked the trailer
    if (::gzdirect(file_) != 0) return false;
    std::ifstream raw(path_, std::ios::binary | std::ios::ate);
    if (!raw || raw.tellg() < 8) return true;
    raw.seekg(-8, std::ios::end);
    unsigned char t[8];
    if (!raw.read(reinterpret_cast<char*>(t), 8)) return true;
    const auto le32 = [&t](int at) {
      return static_cast<unsigned long>(t[at]) | static_cast<unsigned long>(t[at + 1]) << 8 |
             static_cast<unsigned long>(t[at + 2]) << 16 | static_cast<unsigned long>(t[at + 3]) << 24;
    };
    return le32(0) != crc_ || le32(4) != (total_ & 0xffffffffULL);
  }

 private:
  fs::path path_;
  gzFile file_ = nullptr;
  bool in_memory_ = false;
  InflatedBytes memory_;
  std::size_t at_ = 0;
  uLong crc_ = ::crc32(0L, Z_NULL, 0);
  unsigned long long total_ = 0;
};

template <typename T>
T get(const unsigned char* h, int offset, bool swap) {
  T v;
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, h + offset, sizeof(T));
  if (swap) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(bytes[i], bytes[sizeof(T) - 1 - i]);
  }
  std::memcpy(&v, bytes, sizeof(T));
  return v;
}

template <typename T>
void put(unsigned char* h, int offset, T v) {
  std::memcpy(h + offset, &v, sizeof(T));
}

void swap_in_place(unsigned char* data, std::size_t count, int width) {
  for (std::size_t i = 0; i < count; ++i) {
    unsigned char* p = data + i * width;
    for (int b = 0; b < width / 2; ++b) std::swap(p[b], p[width - 1 - b]);
  }
}

Eigen::Matrix3d quaternion_rotation(double b, double c, double d) {
  double a = 1.0 - (b * b + c * c + d * d);
  a = a < 1e-7 ? 0.0 : std::sqrt(a);  // nibabel: tiny negative values are treated as 0
  Eigen::Matrix3d r;
  r << a * a + b * b - c * c - d * d, 2 * b * c - 2 * a * d, 2 * b * d + 2 * a * c, 2 * b * c + 2 * a * d,
      a * a + c * c - b * b - d * d, 2 * c * d - 2 * a * b, 2 * b * d - 2 * a * c, 2 * c * d + 2 * a * b,
      a * a + d * d - c * c - b * b;
  return r;
}

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw InvalidInputError(path.string() + ": " + what);
}

}  // namespace

bool looks_like_nifti(const fs::path& path) {
  const std::string name = path.filename().string();
  auto ends_with = [&](const std::string& s) {
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  return ends_with(".nii") || ends_with(".nii.gz");
}

Volume read_nifti(const fs::path& path, const ReadOptions& options, VolumeInfo* info) {
  GzFile file(path);
  if (!file) fail(path, "cannot open the file; check it exists and is readable");
  unsigned char h[kNifti2HeaderSize] = {};
  const long long got = file.read(h, kNifti1HeaderSize);
  if (got < 0) fail(path, "corrupt gzip data (" + file.error() + "); re-export or re-download the file");
  if (got < kNifti1HeaderSize)
    fail(path, "too short to be a NIfTI file (truncated header); re-export the image");

  bool swap = false;
  int version = 0;
  const int s1 = get<int>(h, 0, false);
  const int s1s = get<int>(h, 0, true);
  if (s1 == kNifti1HeaderSize || s1s == kNifti1HeaderSize) {
    version = 1;
    swap = s1 != kNifti1HeaderSize;
  } else if (s1 == kNifti2HeaderSize || s1s == kNifti2HeaderSize) {
    version = 2;
    swap = s1 != kNifti2HeaderSize;
    if (file.read(h + kNifti1HeaderSize, kNifti2HeaderSize - kNifti1HeaderSize) !=
        kNifti2HeaderSize - kNifti1HeaderSize) {
      fail(path, "truncated NIfTI-2 header; re-export the image");
    }
  } else {
    fail(path, "not a NIfTI image (bad header size field); check the file type");
  }
  const bool magic_ok =
      version == 1 ? (std::memcmp(h + 344, "n+1", 4) == 0) : (std::memcmp(h + 4, "n+2", 3) == 0);
  if (!magic_ok) fail(path, "not a single-file NIfTI image (bad magic); convert it to .nii or .nii.gz");

  std::array<long long, 8> dim{};
  std::array<double, 8> pixdim{};
  int datatype = 0, bitpix = 0, qform_code = 0, sform_code = 0;
  double vox_offset = 0;
  double slope = 0, inter = 0;
  double qb = 0, qc = 0, qd = 0, qx = 0, qy = 0, qz = 0;
  Eigen::Matrix4d srow = Eigen::Matrix4d::Identity();
  if (version == 1) {
    for (int i = 0; i < 8; ++i) dim[i] = get<short>(h, 40 + 2 * i, swap);
    for (int i = 0; i < 8; ++i) pixdim[i] = get<float>(h, 76 + 4 * i, swap);
    datatype = get<short>(h, 70, swap);
    bitpix = get<short>(h, 72, swap);
    vox_offset = get<float>(h, 108, swap);
    slope = get<float>(h, 112, swap);
    inter = get<float>(h, 116, swap);
    qform_code = get<short>(h, 252, swap);
    sform_code = get<short>(h, 254, swap);
    qb = get<float>(h, 256, swap);
    qc = get<float>(h, 260, swap);
    qd = get<float>(h, 264, swap);
    qx = get<float>(h, 268, swap);
    qy = get<float>(h, 272, swap);
    qz = get<float>(h, 276, swap);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) srow(r, c) = get<float>(h, 280 + 16 * r + 4 * c, swap);
  } else {
    for (int i = 0; i < 8; ++i) dim[i] = get<long long>(h, 16 + 8 * i, swap);
    for (int i = 0; i < 8; ++i) pixdim[i] = get<double>(h, 104 + 8 * i, swap);
    datatype = get<short>(h, 12, swap);
    bitpix = get<short>(h, 14, swap);
    vox_offset = static_cast<double>(get<long long>(h, 168, swap));
    slope = get<double>(h, 176, swap);
    inter = get<double>(h, 184, swap);
    qform_code = get<int>(h, 344, swap);
    sform_code = get<int>(h, 348, swap);
    qb = get<double>(h, 352, swap);
    qc = get<double>(h, 360, swap);
    qd = get<double>(h, 368, swap);
    qx = get<double>(h, 376, swap);
    qy = get<double>(h, 384, swap);
    qz = get<double>(h, 392, swap);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) srow(r, c) = get<double>(h, 400 + 32 * r + 8 * c, swap);
  }

  const long long ndim = dim[0];
  if (ndim < 1 || ndim > 7)
    fail(path, "invalid NIfTI dim[0]=" + std::to_string(ndim) + "; the header is corrupt");
  for (long long i = 1; i <= ndim; ++i) {
    if (dim[i] < 1)
      fail(path, "invalid size " + std::to_string(dim[i]) + " along axis " + std::to_string(i) +
                     "; the image is empty or the header is corrupt");
    // NIfTI-2 sizes are 64-bit; the voxel grid's are int (a size cut to 32 bits would read
    // another image).
    if (dim[i] > std::numeric_limits<int>::max())
      fail(path, "invalid size " + std::to_string(dim[i]) + " along axis " + std::to_string(i) +
                     " (more than 2^31 - 1 voxels); the header is corrupt");
  }
  for (long long i = ndim + 1; i <= 7; ++i) dim[i] = 1;
  if (ndim < 3 || dim[3] == 1) {
    fail(path, "is a 2-D image (" + std::to_string(dim[1]) + "x" + std::to_string(dim[2]) +
                   "); brainmatch needs a 3-D volume");
  }
  // dim[4..7] may each be 2^31 - 1: their product is checked in double before it is a count
  // (found by the NIfTI fuzzer: it overflowed long long).
  double volumes_d = 1;
  for (int i = 4; i <= 7; ++i) volumes_d *= static_cast<double>(dim[i]);
  if (volumes_d > std::numeric_limits<int>::max())
    fail(path, "dim[4..7] claim " + std::to_string(volumes_d) + " volumes (more than 2^31 - 1); the header is corrupt");
  long long volumes = 1;
  for (int i = 4; i <= 7; ++i) volumes *= dim[i];
  int pick = 0;
  if (volumes > 1) {
    if (options.volume_index < 0) {
      fail(path, "holds " + std::to_string(volumes) + " volumes (4-D); choose one with --volume N (0-based)");
    }
    if (options.volume_index >= volumes) {
      fail(path, "--volume " + std::to_string(options.volume_index) + " is out of range: the file holds " +
                     std::to_string(volumes) + " volumes");
    }
    pick = options.volume_index;
  }
  for (int i = 1; i <= 3; ++i) {
    if (!(pixdim[i] > 0) || !std::isfinite(pixdim[i])) {
      fail(path, "voxel spacing pixdim[" + std::to_string(i) + "]=" + std::to_string(pixdim[i]) +
                     " is not positive; fix the header (e.g. with nibabel or fslhd/fslmodhd)");
    }
  }
  const int bpv = bytes_per_voxel(datatype);
  if (bpv == 0)
    fail(path, "unsupported NIfTI datatype " + std::to_string(datatype) +
                   " (complex or RGB?); convert it to a scalar type");
  if (bitpix != 8 * bpv)
    fail(path, "bitpix " + std::to_string(bitpix) + " disagrees with datatype " + std::to_string(datatype) +
                   " (" + std::to_string(8 * bpv) + " bits); the header is corrupt, fix it or re-export the image");
  if (volumes == 1 && options.volume_index > 0)
    fail(path, "--volume " + std::to_string(options.volume_index) +
                   " is out of range: the file holds one 3-D volume; leave --volume out");

  // Counted in double: three sizes of up to 2^31 overflow 64 bits. The budget holds the
  // voxels as read (bpv bytes) and their float copy.
  const double voxels = static_cast<double>(dim[1]) * static_cast<double>(dim[2]) * static_cast<double>(dim[3]);
  const double needed_gb = voxels * (4.0 + bpv) / (1024.0 * 1024.0 * 1024.0);
  if (needed_gb > options.max_memory_gb) {
    fail(path, "image of " + std::to_string(dim[1]) + "x" + std::to_string(dim[2]) + "x" +
                   std::to_string(dim[3]) + " voxels needs " + std::to_string(needed_gb) +
                   " GB, over the memory budget of " + std::to_string(options.max_memory_gb) +
                   " GB; raise --max-memory-gb or crop the image");
  }
  VolumeGeometry g;
  g.size = {static_cast<int>(dim[1]), static_cast<int>(dim[2]), static_cast<int>(dim[3])};

  // NIFTI_XFORM_UNKNOWN (0) to NIFTI_XFORM_TEMPLATE_OTHER (5); anything else is a damaged header,
  // not a transform to guess from.
  for (const auto& [name, code] : {std::pair<const char*, int>{"sform_code", sform_code}, {"qform_code", qform_code}}) {
    if (code < 0 || code > 5)
      fail(path, std::string(name) + " " + std::to_string(code) +
                     " is not a NIfTI transform code (0-5); the header is damaged, fix or re-export it");
  }
  std::string transform;
  if (sform_code > 0) {
    g.voxel_to_ras = srow;
    transform = "sform";
  } else if (qform_code > 0) {
    // nibabel refuses a quaternion whose (b, c, d) is longer than 1 (no real a): using it
    // would scale the image.
    const double norm2 = qb * qb + qc * qc + qd * qd;
    if (!std::isfinite(norm2) || norm2 > 1.0 + 1e-6)
      fail(path, "the qform quaternion (quatern_b, quatern_c, quatern_d) = (" + std::to_string(qb) + ", " +
                     std::to_string(qc) + ", " + std::to_string(qd) +
                     ") is not a rotation (longer than 1); fix the header or set an sform");
    double qfac = pixdim[0] < 0 ? -1.0 : 1.0;
    Eigen::Matrix3d r = quaternion_rotation(qb, qc, qd);
    Eigen::Vector3d zooms(pixdim[1], pixdim[2], pixdim[3] * qfac);
    g.voxel_to_ras.topLeftCorner<3, 3>() = r * zooms.asDiagonal();
    g.voxel_to_ras.topRightCorner<3, 1>() = Eigen::Vector3d(qx, qy, qz);
    transform = "qform";
  } else {
    // nibabel's fallback for unset transforms: pixdim scaling, x flipped, centred.
    g.voxel_to_ras = Eigen::Matrix4d::Identity();
    g.voxel_to_ras(0, 0) = -pixdim[1];
    g.voxel_to_ras(1, 1) = pixdim[2];
    g.voxel_to_ras(2, 2) = pixdim[3];
    g.voxel_to_ras(0, 3) = static_cast<double>(dim[1] - 1) / 2.0 * pixdim[1];
    g.voxel_to_ras(1, 3) = -static_cast<double>(dim[2] - 1) / 2.0 * pixdim[2];
    g.voxel_to_ras(2, 3) = -static_cast<double>(dim[3] - 1) / 2.0 * pixdim[3];
    transform = "pixdim";
  }
  const double det = g.voxel_to_ras.topLeftCorner<3, 3>().determinant();
  if (!g.voxel_to_ras.allFinite() || !std::isfinite(det) || !(std::abs(det) >= 1e-12)) {
    fail(path, "the " + transform + " matrix is singular or not finite (zero spacing?); fix the header");
  }
  // A brain MRI voxel is micrometres to centimetres wide; 1e-3 to 1e3 mm leaves room for every
  // real scan and refuses spacings that only a damaged header gives.
  const Eigen::Vector3d spacing = g.spacing();
  for (int i = 0; i < 3; ++i) {
    if (!(spacing[i] >= 1e-3 && spacing[i] <= 1e3)) {
      fail(path, "the " + transform + " gives a voxel spacing of " + std::to_string(spacing[i]) + " mm along axis " +
                     std::to_string(i) + ", outside 0.001-1000 mm; fix the header");
    }
  }

  const long long header_bytes = version == 1 ? kNifti1HeaderSize : kNifti2HeaderSize;
  // vox_offset 0 means "right after the header" (nibabel); anything else must be a whole byte
  // offset past the header (a float field in NIfTI-1: 1e30 or NaN must not be clamped).
  if (!std::isfinite(vox_offset) || vox_offset < 0 || vox_offset != std::floor(vox_offset) ||
      (vox_offset != 0 && vox_offset < static_cast<double>(header_bytes)) || vox_offset > 9.0e15) {
    fail(path, "vox_offset " + std::to_string(vox_offset) + " is not a byte offset past the " +
                   std::to_string(header_bytes) + "-byte header; the header is corrupt, fix it or re-export the image");
  }
  const long long offset = std::max(static_cast<long long>(vox_offset), header_bytes);
  const std::size_t n = g.voxel_count();
  const long long volume_bytes = static_cast<long long>(n) * bpv;
  const long long data_start = offset + static_cast<long long>(pick) * volume_bytes;
  std::error_code size_ec;
  const auto file_bytes = fs::file_size(path, size_ec);
  const bool plain = !size_ec && !file.compressed();
  if (plain && static_cast<double>(file_bytes) < static_cast<double>(data_start) + static_cast<double>(volume_bytes)) {
    // Known before anything is allocated: a header must not make us allocate what the file lacks.
    fail(path, "truncated: the header describes " + std::to_string(volume_bytes) + " bytes of voxel data from byte " +
                   std::to_string(data_start) + " but the file holds " + std::to_string(file_bytes) +
                   " bytes; re-export or re-download the file");
  }
  // One volume: the stream holds the header, any extensions and the voxels, nothing more.
  if (volumes == 1) file.inflate_whole(static_cast<std::size_t>(data_start + volume_bytes));
  if (!file.skip(data_start - header_bytes)) {
    fail(path, "truncated or corrupt: the voxel data is missing (" + file.error() + "); re-export the image");
  }
  // A gzip stream's length is known only once read: the buffer grows with the data that
  // arrives (doubling), so a header that lies about the size costs no more than the file holds.
  std::vector<unsigned char> raw;
  long long read = 0;
  while (read < volume_bytes) {
    const long long grow = std::min(volume_bytes - read, std::max<long long>(read, 64LL << 20));
    raw.resize(static_cast<std::size_t>(read + grow));
    const long long chunk = file.read(raw.data() + read, static_cast<std::size_t>(grow));
    if (chunk < 0) fail(path, "corrupt gzip data (" + file.error() + "); re-export or re-download the file");
    read += chunk;
    if (chunk < grow) break;
  }
  if (read < volume_bytes) {
    fail(path, "truncated: " + std::to_string(read) + " of " + std::to_string(volume_bytes) +
                   " bytes of voxel data; re-export or re-download the file");
  }
  if (volumes == 1) {
    // Reading past the end makes zlib verify the gzip trailer (CRC and length).
    unsigned char extra = 0;
    const long long more = file.read(&extra, 1);
    if (more < 0) fail(path, "corrupt gzip data (" + file.error() + "); re-export or re-download the file");
    if (more > 0)
      fail(path, "holds more data after its " + std::to_string(dim[1]) + "x" + std::to_string(dim[2]) + "x" +
                     std::to_string(dim[3]) +
                     " voxels than the header describes (wrong dims, or files concatenated); fix the header");
    if (file.trailer_missing())
      fail(path, "the gzip stream ends without its trailer (CRC and length): the file is truncated; "
                 "re-export or re-download it");
  }
  file.release_memory();
  if (swap && bpv > 1) swap_in_place(raw.data(), n, bpv);

  Volume v;
  v.geometry = g;
  v.voxels.resize(n);
  auto convert = [&](auto tag) {
    using T = decltype(tag);
    const T* src = reinterpret_cast<const T*>(raw.data());
    for (std::size_t i = 0; i < n; ++i) {
      T value;
      std::memcpy(&value, src + i, sizeof(T));
      v.voxels[i] = static_cast<float>(value);
    }
  };
  switch (datatype) {
    case kDtUint8:
      convert(std::uint8_t{});
      break;
    case kDtInt8:
      convert(std::int8_t{});
      break;
    case kDtInt16:
      convert(std::int16_t{});
      break;
    case kDtUint16:
      convert(std::uint16_t{});
      break;
    case kDtInt32:
      convert(std::int32_t{});
      break;
    case kDtUint32:
      convert(std::uint32_t{});
      break;
    case kDtFloat32:
      convert(float{});
      break;
    case kDtFloat64:
      convert(double{});
      break;
    case kDtInt64:
      convert(std::int64_t{});
      break;
    case kDtUint64:
      convert(std::uint64_t{});
      break;
    default:
      break;
  }
  if (slope != 0 && std::isfinite(slope) && std::isfinite(inter) && !(slope == 1 && inter == 0)) {
    for (float& x : v.voxels) x = static_cast<float>(x * slope + inter);
  }
  if (info != nullptr) {
    info->format = version == 1 ? "nifti1" : "nifti2";
    info->world_transform = transform;
    info->volumes_in_file = static_cast<int>(volumes);
  }
  return v;
}

namespace {

// Quaternion (b, c, d) and qfac of the rotation part of an orthogonal affine, following
// the NIfTI reference implementation (nifti_mat44_to_quatern).
bool to_quaternion(const Eigen::Matrix3d& linear, double& b, double& c, double& d, double& qfac) {
  Eigen::Matrix3d r = linear;
  for (int i = 0; i < 3; ++i) r.col(i).normalize();
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4) return false;
  qfac = 1.0;
  if (r.determinant() < 0) {
    qfac = -1.0;
    r.col(2) = -r.col(2);
  }
  double a = r.trace() + 1.0;
  if (a > 0.5) {
    a = 0.5 * std::sqrt(a);
    b = 0.25 * (r(2, 1) - r(1, 2)) / a;
    c = 0.25 * (r(0, 2) - r(2, 0)) / a;
    d = 0.25 * (r(1, 0) - r(0, 1)) / a;
  } else {
    const double xd = 1.0 + r(0, 0) - (r(1, 1) + r(2, 2));
    const double yd = 1.0 + r(1, 1) - (r(0, 0) + r(2, 2));
    const double zd = 1.0 + r(2, 2) - (r(0, 0) + r(1, 1));
    if (xd > 1.0) {
      b = 0.5 * std::sqrt(xd);
      c = 0.25 * (r(0, 1) + r(1, 0)) / b;
      d = 0.25 * (r(0, 2) + r(2, 0)) / b;
      a = 0.25 * (r(2, 1) - r(1, 2)) / b;
    } else if (yd > 1.0) {
      c = 0.5 * std::sqrt(yd);
      b = 0.25 * (r(0, 1) + r(1, 0)) / c;
      d = 0.25 * (r(1, 2) + r(2, 1)) / c;
      a = 0.25 * (r(0, 2) - r(2, 0)) / c;
    } else {
      d = 0.5 * std::sqrt(zd);
      b = 0.25 * (r(0, 2) + r(2, 0)) / d;
      c = 0.25 * (r(1, 2) + r(2, 1)) / d;
      a = 0.25 * (r(1, 0) - r(0, 1)) / d;
    }
    if (a < 0) {
      b = -b;
      c = -c;
      d = -d;
    }
  }
  return true;
}

}  // namespace

std::string encode_nifti_impl(const Volume& volume, NiftiType type, const NiftiHeaderOptions& opt,
                              int gzip_level, const std::string& name) {
  const auto& g = volume.geometry;
  if (volume.voxels.size() != g.voxel_count()) {
    throw InvalidInputError(name + ": volume size and voxel buffer disagree");
  }
  unsigned char h[352] = {};
  put<int>(h, 0, kNifti1HeaderSize);
  const int volumes = std::max(1, opt.extra_volumes);
  put<short>(h, 40, static_cast<short>(volumes > 1 ? 4 : 3));
  for (int i = 0; i < 3; ++i) put<short>(h, 42 + 2 * i, static_cast<short>(g.size[i]));
  for (int i = 4; i < 8; ++i) put<short>(h, 40 + 2 * i, static_cast<short>(i == 4 ? volumes : 1));
  short datatype = kDtFloat32, bitpix = 32;
  switch (type) {
    case NiftiType::kUint8:
      datatype = kDtUint8;
      bitpix = 8;
      break;
    case NiftiType::kInt16:
      datatype = kDtInt16;
      bitpix = 16;
      break;
    case NiftiType::kInt32:
      datatype = kDtInt32;
      bitpix = 32;
      break;
    case NiftiType::kFloat32:
      datatype = kDtFloat32;
      bitpix = 32;
      break;
  }
  put<short>(h, 70, datatype);
  put<short>(h, 72, bitpix);
  const Eigen::Vector3d sp = g.spacing();
  double b = 0, c = 0, d = 0, qfac = 1;
  const bool orthogonal = to_quaternion(g.voxel_to_ras.topLeftCorner<3, 3>(), b, c, d, qfac);
  put<float>(h, 76, static_cast<float>(qfac));
  for (int i = 0; i < 3; ++i) {
    const float pd = opt.pixdim_override[i] != 0 ? opt.pixdim_override[i] : static_cast<float>(sp[i]);
    put<float>(h, 80 + 4 * i, pd);
  }
  put<float>(h, 92, 1.0f);
  put<float>(h, 108, 352.0f);
  put<float>(h, 112, 1.0f);
  put<float>(h, 116, 0.0f);
  h[123] = 2 | 8;  // mm, seconds
  std::strncpy(reinterpret_cast<char*>(h + 148), ("brainmatch " + version()).c_str(), 79);
  const int qcode = orthogonal ? opt.qform_code : 0;
  put<short>(h, 252, static_cast<short>(qcode));
  put<short>(h, 254, static_cast<short>(opt.sform_code));
  if (opt.fill_qform && orthogonal) {
    put<float>(h, 256, static_cast<float>(b));
    put<float>(h, 260, static_cast<float>(c));
    put<float>(h, 264, static_cast<float>(d));
    for (int i = 0; i < 3; ++i) put<float>(h, 268 + 4 * i, static_cast<float>(g.voxel_to_ras(i, 3)));
  }
  if (opt.fill_sform) {
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col)
        put<float>(h, 280 + 16 * r + 4 * col, static_cast<float>(g.voxel_to_ras(r, col)));
  }
  std::memcpy(h + 344, "n+1\0", 4);

  // Header and voxels in one buffer (the first volume's voxels written in place, the others
  // copied from it), so that no second volume-sized block is made.
  const std::size_t n = volume.voxels.size();
  const std::size_t volume_bytes = n * static_cast<std::size_t>(bitpix / 8);
  std::string bytes(sizeof(h) + volume_bytes * static_cast<std::size_t>(volumes), '\0');
  std::memcpy(bytes.data(), h, sizeof(h));
  char* data = bytes.data() + sizeof(h);
  for (std::size_t i = 0; i < n; ++i) {
    const float x = volume.voxels[i];
    switch (type) {
      case NiftiType::kUint8: {
        const auto v = static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L));
        std::memcpy(&data[i], &v, 1);
        break;
      }
      case NiftiType::kInt16: {
        const auto v = static_cast<std::int16_t>(std::clamp(std::lround(x), -32768L, 32767L));
        std::memcpy(&data[2 * i], &v, 2);
        break;
      }
      case NiftiType::kInt32: {
        const auto v = static_cast<std::int32_t>(std::lround(x));
        std::memcpy(&data[4 * i], &v, 4);
        break;
      }
      case NiftiType::kFloat32:
        std::memcpy(&data[4 * i], &x, 4);
        break;
    }
  }
  for (int k = 1; k < volumes; ++k) std::memcpy(data + k * volume_bytes, data, volume_bytes);

  if (gzip_level == 0) return bytes;
  // A gzip stream (deflate with a gzip header; libdeflate's level scale, 1..12).
  return deflate_bytes(bytes.data(), bytes.size(), gzip_level, DeflateFormat::kGzip);
}

void write_nifti_impl(const fs::path& path, const Volume& volume, NiftiType type,
                      const NiftiHeaderOptions& opt) {
  const std::string name = path.filename().string();
  const bool gz = name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0;
  write_file_atomically(path, encode_nifti_impl(volume, type, opt, gz ? 6 : 0, path.string()));
}

}  // namespace brainmatch::volume::detail
