#pragma once
#include "brainmatch/cohort/cohort.h"
#include "brainmatch/pipeline/transfer_pipeline.h"

namespace brainmatch::cohort {

//! The transfer options every subject of the cohort is run with.
pipeline::TransferOptions transfer_options(const CohortOptions& c, int threads);

}  // namespace brainmatch::cohort
