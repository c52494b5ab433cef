#include "brainmatch/core/version.h"

namespace brainmatch {

std::string version() { return BRAINMATCH_VERSION; }

}  // namespace brainmatch
