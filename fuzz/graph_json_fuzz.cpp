// libFuzzer target: the sulcus-graph JSON reader (segmentation::from_json).
#include <string>

#include "brainmatch/segmentation/graph.h"
#include "fuzz_support.h"

using namespace brainmatch;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string source = "graph/level-0.json";
  fuzz::expect_clean(source, [&] {
    const segmentation::SulcusGraphFile g = segmentation::from_json(text, source);
    const auto n = static_cast<int>(g.nodes.size());
    for (const auto& e : g.edges) {
      fuzz::require(e.a >= 1 && e.a <= n && e.b >= 1 && e.b <= n && e.a != e.b,
                    "edges join sulci of the graph");
    }
  });
  return 0;
}
