#pragma once
// Test support: NIfTI files with headers of every kind (sform / qform codes, unfilled
// transforms, pixdim overrides, extra volumes), written by the module's own NIfTI writer.
#include <filesystem>

#include "../src/nifti.h"

namespace brainmatch::volume {

inline void write_nifti_with_header(const std::filesystem::path& path, const Volume& volume, NiftiType type,
                                    const NiftiHeaderOptions& header) {
  detail::write_nifti_impl(path, volume, type, header);
}

}  // namespace brainmatch::volume
