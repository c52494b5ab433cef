#include "brainmatch/core/error.h"

namespace brainmatch {

std::string version() { return BRAINMATCH_VERSION; }

}  // namespace brainmatch
