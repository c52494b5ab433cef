#include "brainmatch/core/version.h"

namespace brainmatch {

std::string version() { return BRAINMATCH_VERSION; }

std::string code_url() { return BRAINMATCH_CODE_URL; }

}  // namespace brainmatch
