#pragma once
// Internal: the NIfTI reader and writer (see nifti.cpp for why brainmatch has its own).
#include <filesystem>

#include "brainmatch/volume/io.h"

namespace brainmatch::volume::detail {

bool looks_like_nifti(const std::filesystem::path& path);
Volume read_nifti(const std::filesystem::path& path, const ReadOptions& options, VolumeInfo* info);
void write_nifti_impl(const std::filesystem::path& path, const Volume& volume, NiftiType type,
                      const NiftiHeaderOptions& opt);

}  // namespace brainmatch::volume::detail
