// libFuzzer target: the look-up table reader (pipeline::read_lut: BIDS TSV or mricron lists).
#include <set>

#include "brainmatch/pipeline/transfer_pipeline.h"
#include "fuzz_support.h"

using namespace brainmatch;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = fuzz::scratch() / "lut.tsv";
  fuzz::write_file(path, data, size);
  fuzz::expect_clean(path.string(), [&] {
    const auto lut = pipeline::read_lut(path);
    std::set<int> seen;
    for (const auto& e : lut) {
      fuzz::require(seen.insert(e.index).second, "label indices are unique");
      fuzz::require(!e.name.empty(), "labels have names");
    }
  });
  return 0;
}
