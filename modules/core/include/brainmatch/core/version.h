#pragma once
//! \file The brainmatch version, as written into every output's metadata.
#include <string>

namespace brainmatch {

//! The brainmatch version string ("0.1.0").
std::string version();

}  // namespace brainmatch
