#include "brainmatch/core/input_file.h"

#include "brainmatch/core/error.h"

namespace brainmatch {

namespace fs = std::filesystem;

void require_regular_file(const fs::path& path, const std::string& what) {
  std::error_code ec;
  const fs::file_status s = fs::status(path, ec);
  if (ec && s.type() != fs::file_type::not_found)
    throw InvalidInputError(path.string() + ": cannot open " + what + " (" + ec.message() + "); check the path");
  switch (s.type()) {
    case fs::file_type::regular:
      return;
    case fs::file_type::not_found:
      throw InvalidInputError(path.string() + ": no such file (" + what + "); check the path");
    case fs::file_type::directory:
      throw InvalidInputError(path.string() + ": is a folder, not " + what + "; give a file");
    default:
      throw InvalidInputError(path.string() + ": is not a regular file (a named pipe, device or socket); give " +
                              what + " as a file");
  }
}

std::string without_bom(std::string text) {
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  return text;
}

}  // namespace brainmatch
