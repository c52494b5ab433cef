#pragma once
//! \file The brainmatch version, as written into every output's metadata.
#include <string>

namespace brainmatch {

//! The brainmatch version string ("0.1.0").
std::string version();

//! Where brainmatch's source code is published, as the build was configured
//! (`cmake -DBRAINMATCH_CODE_URL=...`, e.g. by a packager); empty when not given. A cohort's
//! dataset_description.json records it as GeneratedBy CodeURL.
std::string code_url();

}  // namespace brainmatch
