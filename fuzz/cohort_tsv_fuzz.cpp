// libFuzzer target: the cohort's subject list (cohort::find_subjects on a TSV with columns
// subject_id and path). Two T1 files and a DICOM-like folder exist beside it, so valid rows
// reach the path checks.
#include <set>

#include "brainmatch/cohort/dataset.h"
#include "fuzz_support.h"

using namespace brainmatch;
namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const fs::path dir = [] {
    const fs::path d = fuzz::scratch() / "cohort";
    fs::create_directories(d / "dicom");
    for (const char* f : {"a.nii.gz", "b.nii", "dicom/1.dcm"}) fuzz::write_file(d / f, nullptr, 0);
    return d;
  }();
  const fs::path tsv = dir / "subjects.tsv";
  fuzz::write_file(tsv, data, size);
  fuzz::expect_clean(tsv.string(), [&] {
    const auto subjects = cohort::find_subjects(tsv);
    std::set<std::string> ids;
    for (const auto& s : subjects) {
      fuzz::require(ids.insert(s.id).second, "subject ids are unique");
      fuzz::require(s.id.rfind("sub-", 0) == 0 && s.id.find('/') == std::string::npos && s.id.find("..") == std::string::npos,
                    "subject ids are sub-<label>, with no path in them");
      fuzz::require(!s.folder.is_absolute() && s.folder.string().find("..") == std::string::npos,
                    "a subject's output folder stays inside the cohort folder");
    }
  });
  return 0;
}
