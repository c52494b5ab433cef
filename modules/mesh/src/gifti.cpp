#include "brainmatch/mesh/gifti.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/deflate.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/input_file.h"

namespace brainmatch::mesh {

namespace {

constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

// Appends the base64 of in[0, size) to out.
void append_base64(std::string& out, const void* data, std::size_t size) {
  const auto* in = static_cast<const std::uint8_t*>(data);
  const auto byte = [&](std::size_t i) { return static_cast<unsigned>(in[i]); };
  std::size_t at = out.size();
  out.resize(at + (size + 2) / 3 * 4);
  char* o = out.data();
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const unsigned v = (byte(i) << 16) | (byte(i + 1) << 8) | byte(i + 2);
    o[at++] = kB64[(v >> 18) & 63];
    o[at++] = kB64[(v >> 12) & 63];
    o[at++] = kB64[(v >> 6) & 63];
    o[at++] = kB64[v & 63];
  }
  if (i < size) {
    unsigned v = byte(i) << 16;
    if (i + 1 < size) v |= byte(i + 1) << 8;
    o[at++] = kB64[(v >> 18) & 63];
    o[at++] = kB64[(v >> 12) & 63];
    o[at++] = i + 1 < size ? kB64[(v >> 6) & 63] : '=';
    o[at++] = '=';
  }
}

std::string base64_decode(const std::string& in) {
  int table[256];
  std::fill(std::begin(table), std::end(table), -1);
  for (int i = 0; i < 64; ++i) table[static_cast<unsigned char>(kB64[i])] = i;
  std::string out;
  out.reserve(in.size() * 3 / 4);
  unsigned buffer = 0;
  int bits = 0;
  for (unsigned char c : in) {
    const int v = table[c];
    if (v < 0) continue;  // whitespace, padding
    buffer = (buffer << 6) | static_cast<unsigned>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((buffer >> bits) & 0xff);
    }
  }
  return out;
}

std::string zlib_compress(const void* in, std::size_t in_size) {
  return deflate_bytes(in, in_size, 1, DeflateFormat::kZlib);
}

std::string zlib_decompress(const std::string& in, std::size_t expected) {
  std::optional<std::string> out = inflate_zlib(in.data(), in.size(), expected);
  if (!out) throw IoError("corrupt compressed data array");
  return std::move(*out);
}

std::string cdata(const std::string& s) { return "<![CDATA[" + s + "]]>"; }

std::string metadata_xml(const std::map<std::string, std::string>& md, const std::string& indent) {
  if (md.empty()) return indent + "<MetaData/>\n";
  std::string out = indent + "<MetaData>\n";
  for (const auto& [k, v] : md) {
    out += indent + "  <MD><Name>" + cdata(k) + "</Name><Value>" + cdata(v) + "</Value></MD>\n";
  }
  return out + indent + "</MetaData>\n";
}

// --- a small reader for the XML subset GIFTI uses ---

std::string attribute(const std::string& tag, const std::string& name) {
  const std::string key = name + "=\"";
  std::size_t p = 0;
  while ((p = tag.find(key, p)) != std::string::npos) {
    if (p == 0 || std::isspace(static_cast<unsigned char>(tag[p - 1]))) {
      const std::size_t start = p + key.size();
      return tag.substr(start, tag.find('"', start) - start);
    }
    p += key.size();
  }
  return {};
}

// The attribute `name` of `tag` as an integer in [lo, hi] (the whole value, decimal), or
// InvalidInputError naming the file, the element and the attribute.
long long int_attribute(const std::filesystem::path& path, const char* element, const std::string& tag,
                        const char* name, long long lo, long long hi) {
  const std::string v = attribute(tag, name);
  char* end = nullptr;
  errno = 0;
  const long long x = v.empty() ? 0 : std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || errno != 0 || *end != '\0' || x < lo || x > hi) {
    throw InvalidInputError(path.string() + ": " + element + " " + name + "=\"" + v.substr(0, 40) +
                            "\" is not an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                            "]; the file is damaged or not written by a GIFTI writer");
  }
  return x;
}

// The attribute `name` of `tag` as a finite number (`fallback` when absent), or InvalidInputError.
float float_attribute(const std::filesystem::path& path, const char* element, const std::string& tag,
                      const char* name, float fallback) {
  const std::string v = attribute(tag, name);
  if (v.empty()) return fallback;
  char* end = nullptr;
  const float x = std::strtof(v.c_str(), &end);
  if (*end != '\0' || !std::isfinite(x)) {
    throw InvalidInputError(path.string() + ": " + element + " " + name + "=\"" + v.substr(0, 40) +
                            "\" is not a number; the file is damaged or not written by a GIFTI writer");
  }
  return x;
}

std::string strip_cdata(const std::string& s) {
  const auto b = s.find("<![CDATA[");
  if (b != std::string::npos) {
    const auto e = s.find("]]>", b);
    return s.substr(b + 9, e - b - 9);
  }
  const auto first = s.find_first_not_of(" \t\r\n");
  const auto last = s.find_last_not_of(" \t\r\n");
  return first == std::string::npos ? std::string() : s.substr(first, last - first + 1);
}

std::string between(const std::string& s, const std::string& open, const std::string& close,
                    std::size_t from = 0, std::size_t* end = nullptr) {
  const auto b = s.find(open, from);
  if (b == std::string::npos) return {};
  const auto e = s.find(close, b + open.size());
  if (e == std::string::npos) return {};
  if (end != nullptr) *end = e + close.size();
  return s.substr(b + open.size(), e - b - open.size());
}

std::map<std::string, std::string> parse_metadata(const std::string& block) {
  std::map<std::string, std::string> md;
  std::size_t p = 0;
  while (true) {
    std::size_t end = 0;
    const std::string entry = between(block, "<MD>", "</MD>", p, &end);
    if (end == 0) break;
    md[strip_cdata(between(entry, "<Name>", "</Name>"))] = strip_cdata(between(entry, "<Value>", "</Value>"));
    p = end;
  }
  return md;
}

}  // namespace

std::string encode_gifti(const GiftiFile& file) {
  std::string doc;
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!DOCTYPE GIFTI SYSTEM \"http://www.nitrc.org/frs/download.php/115/gifti.dtd\">\n"
    << "<GIFTI Version=\"1.0\" NumberOfDataArrays=\"" << file.arrays.size() << "\">\n";
  x << metadata_xml(file.metadata, "  ");
  if (file.labels.empty()) {
    x << "  <LabelTable/>\n";
  } else {
    x << "  <LabelTable>\n";
    for (const auto& l : file.labels) {
      char rgba[128];
      std::snprintf(rgba, sizeof(rgba), " Red=\"%.6g\" Green=\"%.6g\" Blue=\"%.6g\" Alpha=\"%.6g\"",
                    l.rgba[0], l.rgba[1], l.rgba[2], l.rgba[3]);
      x << "    <Label Key=\"" << l.key << "\"" << rgba << ">" << cdata(l.name) << "</Label>\n";
    }
    x << "  </LabelTable>\n";
  }
  for (const auto& a : file.arrays) {
    const std::size_t n = static_cast<std::size_t>(a.rows) * a.columns;
    if ((a.is_float ? a.floats.size() : a.ints.size()) != n) {
      throw InvalidInputError("GIFTI array " + a.intent + ": size does not match rows x columns");
    }
    x << "  <DataArray Intent=\"" << a.intent << "\" DataType=\""
      << (a.is_float ? "NIFTI_TYPE_FLOAT32" : "NIFTI_TYPE_INT32")
      << "\" ArrayIndexingOrder=\"RowMajorOrder\" Dimensionality=\"" << (a.columns > 1 ? 2 : 1)
      << "\" Dim0=\"" << a.rows << "\"";
    if (a.columns > 1) x << " Dim1=\"" << a.columns << "\"";
    x << " Encoding=\"" << (a.compress ? "GZipBase64Binary" : "Base64Binary")
      << "\" Endian=\"LittleEndian\" ExternalFileName=\"\" "
         "ExternalFileOffset=\"\">\n";
    x << metadata_xml(a.metadata, "    ");
    if (a.intent == "NIFTI_INTENT_POINTSET") {
      x << "    <CoordinateSystemTransformMatrix>\n"
        << "      <DataSpace>" << cdata("NIFTI_XFORM_SCANNER_ANAT") << "</DataSpace>\n"
        << "      <TransformedSpace>" << cdata("NIFTI_XFORM_SCANNER_ANAT") << "</TransformedSpace>\n"
        << "      <MatrixData>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</MatrixData>\n"
        << "    </CoordinateSystemTransformMatrix>\n";
    }
    x << "    <Data>";
    // The markup so far, then the data (compressed) straight from the array (float and int32
    // are 4 bytes, little-endian here) and encoded in place: no copies of the large parts.
    doc += x.str();
    x.str({});
    const void* raw = a.is_float ? static_cast<const void*>(a.floats.data()) : a.ints.data();
    if (a.compress) {
      const std::string z = zlib_compress(raw, n * 4);
      append_base64(doc, z.data(), z.size());
    } else {
      append_base64(doc, raw, n * 4);
    }
    x << "</Data>\n  </DataArray>\n";
  }
  x << "</GIFTI>\n";
  doc += x.str();
  return doc;
}

void write_gifti(const std::filesystem::path& path, const GiftiFile& file) {
  write_file_atomically(path, encode_gifti(file));
}

GiftiFile read_gifti(const std::filesystem::path& path) {
  require_regular_file(path, "a GIFTI file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open GIFTI file; check the path");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string xml = ss.str();
  if (xml.find("<GIFTI") == std::string::npos) {
    throw InvalidInputError(path.string() + ": not a GIFTI file (no <GIFTI> element)");
  }
  GiftiFile file;
  const auto first_array = xml.find("<DataArray");
  const std::string head = xml.substr(0, first_array);
  file.metadata = parse_metadata(between(head, "<MetaData>", "</MetaData>"));
  const std::string table = between(xml, "<LabelTable>", "</LabelTable>");
  std::size_t p = 0;
  while (true) {
    const auto b = table.find("<Label ", p);
    if (b == std::string::npos) break;
    const auto close = table.find('>', b);
    const auto e = table.find("</Label>", close);
    const std::string tag = table.substr(b, close - b);
    GiftiLabel l;
    l.key = static_cast<int>(int_attribute(path, "Label", tag, "Key", INT32_MIN, INT32_MAX));
    const char* names[4] = {"Red", "Green", "Blue", "Alpha"};
    for (int i = 0; i < 4; ++i) l.rgba[i] = float_attribute(path, "Label", tag, names[i], l.rgba[i]);
    l.name = strip_cdata(table.substr(close + 1, e - close - 1));
    file.labels.push_back(l);
    p = e;
  }
  p = 0;
  while ((p = xml.find("<DataArray", p)) != std::string::npos) {
    const auto close = xml.find('>', p);
    const std::string tag = xml.substr(p, close - p);
    const auto end = xml.find("</DataArray>", close);
    if (end == std::string::npos)
      throw InvalidInputError(path.string() + ": truncated GIFTI (unclosed DataArray)");
    const std::string body = xml.substr(close + 1, end - close - 1);
    GiftiArray a;
    a.intent = attribute(tag, "Intent");
    const std::string type = attribute(tag, "DataType");
    const std::string encoding = attribute(tag, "Encoding");
    const auto dims = int_attribute(path, "DataArray", tag, "Dimensionality", 1, 2);
    a.rows = static_cast<int>(int_attribute(path, "DataArray", tag, "Dim0", 0, INT32_MAX));
    a.columns = dims > 1 ? static_cast<int>(int_attribute(path, "DataArray", tag, "Dim1", 1, 16)) : 1;
    const std::size_t n = static_cast<std::size_t>(a.rows) * a.columns;
    if (type != "NIFTI_TYPE_FLOAT32" && type != "NIFTI_TYPE_INT32" && type != "NIFTI_TYPE_UINT8") {
      throw InvalidInputError(path.string() + ": DataArray DataType '" + type +
                              "' is not read by brainmatch (FLOAT32, INT32 or UINT8); convert the file");
    }
    if (encoding != "ASCII" && encoding != "Base64Binary" && encoding != "GZipBase64Binary") {
      throw InvalidInputError(path.string() + ": DataArray Encoding '" + encoding +
                              "' is not read by brainmatch (ASCII, Base64Binary or GZipBase64Binary); "
                              "convert the file (e.g. with nibabel)");
    }
    const std::string order = attribute(tag, "ArrayIndexingOrder");
    if (!order.empty() && order != "RowMajorOrder" && order != "ColumnMajorOrder") {
      throw InvalidInputError(path.string() + ": DataArray ArrayIndexingOrder '" + order +
                              "' is neither RowMajorOrder nor ColumnMajorOrder; the file is damaged");
    }
    const int width = type == "NIFTI_TYPE_UINT8" ? 1 : 4;
    const std::string data = strip_cdata(between(body, "<Data>", "</Data>"));
    // Before anything is allocated: the data must be able to hold n values (ASCII: a digit and
    // a separator each; base64: 4 characters per 3 bytes; gzip: at most 1032 to 1).
    const double room = encoding == "ASCII" ? (static_cast<double>(data.size()) + 1) / 2
                        : encoding == "GZipBase64Binary" ? 1032.0 * 0.75 * static_cast<double>(data.size()) / width
                                                         : 0.75 * static_cast<double>(data.size()) / width;
    if (static_cast<double>(n) > room + 1) {
      throw InvalidInputError(path.string() + ": DataArray claims " + std::to_string(a.rows) + " x " +
                              std::to_string(a.columns) + " values but holds " + std::to_string(data.size()) +
                              " characters of data; the file is damaged or truncated");
    }
    a.metadata = parse_metadata(between(body, "<MetaData>", "</MetaData>"));
    std::string raw;
    try {
      if (encoding == "ASCII") {
        std::istringstream values(data);
        raw.resize(n * 4);
        for (std::size_t i = 0; i < n; ++i) {
          double v = 0;
          const bool is_float = type == "NIFTI_TYPE_FLOAT32";
          const double top = is_float ? std::numeric_limits<float>::max()
                                      : type == "NIFTI_TYPE_UINT8" ? 255.0 : std::numeric_limits<std::int32_t>::max();
          const double bottom = is_float ? -top : type == "NIFTI_TYPE_UINT8" ? 0.0 : std::numeric_limits<std::int32_t>::min();
          if (!(values >> v) || !(v >= bottom && v <= top) || (!is_float && v != std::floor(v))) {
            throw InvalidInputError(path.string() + ": ASCII value " + std::to_string(i) + " of a " + type +
                                    " DataArray is missing, not a number or out of range; the file is damaged");
          }
          if (is_float) {
            const float f = static_cast<float>(v);
            std::memcpy(&raw[4 * i], &f, 4);
          } else {
            const auto k = static_cast<std::int32_t>(v);
            std::memcpy(&raw[4 * i], &k, 4);
          }
        }
      } else {
        raw = base64_decode(data);
        if (encoding == "GZipBase64Binary") raw = zlib_decompress(raw, n * width);
      }
    } catch (const std::exception& e) {
      throw InvalidInputError(path.string() + ": " + e.what());
    }
    if (raw.size() != n * (encoding == "ASCII" ? 4 : width)) {
      throw InvalidInputError(path.string() + ": data array size does not match its dimensions");
    }
    if (attribute(tag, "Endian") == "BigEndian" && width == 4) {
      for (std::size_t i = 0; i < n; ++i) {
        std::swap(raw[4 * i], raw[4 * i + 3]);
        std::swap(raw[4 * i + 1], raw[4 * i + 2]);
      }
    }
    a.is_float = type == "NIFTI_TYPE_FLOAT32";
    if (a.is_float) {
      a.floats.resize(n);
      if (n > 0) std::memcpy(a.floats.data(), raw.data(), n * 4);  // an empty vector's data() may be null
    } else if (width == 1 && encoding != "ASCII") {
      a.ints.assign(reinterpret_cast<const unsigned char*>(raw.data()),
                    reinterpret_cast<const unsigned char*>(raw.data()) + raw.size());
    } else {
      a.ints.resize(n);
      if (n > 0) std::memcpy(a.ints.data(), raw.data(), n * 4);
    }
    if (order == "ColumnMajorOrder" && a.columns > 1) {  // to the row-major order GiftiArray holds
      const auto transpose = [&](auto& values) {
        auto copy = values;
        for (std::size_t r = 0; r < static_cast<std::size_t>(a.rows); ++r)
          for (std::size_t c = 0; c < static_cast<std::size_t>(a.columns); ++c)
            values[r * a.columns + c] = copy[c * a.rows + r];
      };
      if (a.is_float) transpose(a.floats); else transpose(a.ints);
    }
    file.arrays.push_back(std::move(a));
    p = end;
  }
  return file;
}

void set_structure(GiftiFile& file, const GiftiStructure& structure) {
  if (structure.primary.empty()) throw std::invalid_argument("set_structure: no primary structure");
  auto tag = [&](std::map<std::string, std::string>& md) {
    md["AnatomicalStructurePrimary"] = structure.primary;
    if (structure.secondary.empty()) {
      md.erase("AnatomicalStructureSecondary");
    } else {
      md["AnatomicalStructureSecondary"] = structure.secondary;
    }
  };
  tag(file.metadata);
  for (auto& a : file.arrays) {
    if (a.intent != "NIFTI_INTENT_POINTSET") continue;
    tag(a.metadata);
    a.metadata["GeometricType"] = "Anatomical";
  }
}

GiftiFile surface_to_gifti(const TriangleMesh& mesh, const GiftiStructure& structure) {
  GiftiFile file;
  GiftiArray points;
  points.intent = "NIFTI_INTENT_POINTSET";
  points.rows = mesh.vertex_count();
  points.columns = 3;
  points.floats.reserve(static_cast<std::size_t>(points.rows) * 3);
  for (const auto& v : mesh.vertices) {
    for (int i = 0; i < 3; ++i) points.floats.push_back(static_cast<float>(v[i]));
  }
  GiftiArray tris;
  tris.intent = "NIFTI_INTENT_TRIANGLE";
  tris.is_float = false;
  tris.rows = mesh.face_count();
  tris.columns = 3;
  tris.ints.reserve(static_cast<std::size_t>(tris.rows) * 3);
  for (const auto& f : mesh.faces) tris.ints.insert(tris.ints.end(), f.begin(), f.end());
  tris.metadata["TopologicalType"] = "Closed";
  file.arrays = {std::move(points), std::move(tris)};
  set_structure(file, structure);
  return file;
}

TriangleMesh gifti_to_surface(const GiftiFile& file, const std::filesystem::path& source) {
  const GiftiArray* points = nullptr;
  const GiftiArray* tris = nullptr;
  for (const auto& a : file.arrays) {
    if (a.intent == "NIFTI_INTENT_POINTSET" && points == nullptr) points = &a;
    if (a.intent == "NIFTI_INTENT_TRIANGLE" && tris == nullptr) tris = &a;
  }
  if (points == nullptr || tris == nullptr || points->columns != 3 || tris->columns != 3 ||
      !points->is_float || tris->is_float) {
    throw InvalidInputError(source.string() +
                            ": not a GIFTI surface (needs float POINTSET and int TRIANGLE arrays)");
  }
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<std::size_t>(points->rows));
  for (int i = 0; i < points->rows; ++i) {
    mesh.vertices[i] =
        Eigen::Vector3d(points->floats[3 * i], points->floats[3 * i + 1], points->floats[3 * i + 2]);
    if (!mesh.vertices[i].allFinite()) {
      throw InvalidInputError(source.string() + ": vertex " + std::to_string(i) +
                              " has a NaN or infinite coordinate; the surface is damaged");
    }
  }
  mesh.faces.resize(static_cast<std::size_t>(tris->rows));
  for (int i = 0; i < tris->rows; ++i) {
    for (int k = 0; k < 3; ++k) {
      const int v = tris->ints[3 * i + k];
      if (v < 0 || v >= points->rows) {
        throw InvalidInputError(source.string() + ": triangle " + std::to_string(i) +
                                " refers to a missing vertex");
      }
      mesh.faces[i][k] = v;
    }
  }
  return mesh;
}

}  // namespace brainmatch::mesh
