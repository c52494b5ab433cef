// libFuzzer target: the atlas manifest reader (pipeline::load_atlas with a mutated
// manifest.json). The rest of the atlas is a valid one, copied once into the scratch folder
// from $BRAINMATCH_FUZZ_ATLAS (scripts/fuzz builds a small phantom atlas for it), without its
// surfaces: every field of the manifest is read and checked before the first surface, and
// without them an input ends in milliseconds instead of a second of curvature per level (the
// surfaces, graphs, labels and LUT have fuzzers of their own).
#include <cstdlib>

#include "brainmatch/pipeline/transfer_pipeline.h"
#include "fuzz_support.h"

using namespace brainmatch;
namespace fs = std::filesystem;

namespace {

const fs::path& atlas_copy() {
  static const fs::path dir = [] {
    const char* from = std::getenv("BRAINMATCH_FUZZ_ATLAS");
    if (from == nullptr || !fs::is_directory(from)) {
      std::fprintf(stderr, "fuzz: set BRAINMATCH_FUZZ_ATLAS to a brainmatch atlas folder (scripts/fuzz does)\n");
      std::exit(2);
    }
    const fs::path d = fuzz::scratch() / "atlas";
    fs::remove_all(d);
    fs::copy(from, d, fs::copy_options::recursive);
    fs::remove_all(d / "surf");
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path& dir = atlas_copy();
  fuzz::write_file(dir / "manifest.json", data, size);
  // An error may name the manifest or the atlas file it points to: both lie in the folder.
  fuzz::expect_clean(dir.string(), [&] {
    pipeline::load_atlas(dir);
    fuzz::require(false, "an atlas without its surfaces was loaded");
  });
  return 0;
}
