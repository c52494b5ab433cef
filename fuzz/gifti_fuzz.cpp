// libFuzzer target: the GIFTI reader (read_gifti) and the surface it gives (gifti_to_surface).
#include <cmath>

#include "brainmatch/mesh/gifti.h"
#include "fuzz_support.h"

using namespace brainmatch;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = fuzz::scratch() / "input.surf.gii";
  fuzz::write_file(path, data, size);
  fuzz::expect_clean(path.string(), [&] {
    const mesh::GiftiFile file = mesh::read_gifti(path);
    for (const auto& a : file.arrays) {
      fuzz::require(a.rows >= 0 && a.columns >= 1, "array dimensions are positive");
      const std::size_t n = static_cast<std::size_t>(a.rows) * static_cast<std::size_t>(a.columns);
      fuzz::require((a.is_float ? a.floats.size() : a.ints.size()) == n, "values match Dim0 x Dim1");
    }
    const mesh::TriangleMesh m = mesh::gifti_to_surface(file, path);
    for (const auto& v : m.vertices) fuzz::require(v.allFinite(), "surface vertices are finite");
    for (const auto& f : m.faces)
      for (int i : f) fuzz::require(i >= 0 && i < m.vertex_count(), "triangle indices name vertices");
  });
  return 0;
}
