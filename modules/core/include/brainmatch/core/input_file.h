#pragma once
//! \file The check every reader makes before it opens a file it was given.
#include <filesystem>
#include <string>

namespace brainmatch {

//! Throws InvalidInputError naming `path` and `what` (e.g. "the look-up table") unless it is a
//! regular file, symbolic links followed: missing, a loop of links, a folder, and a named pipe,
//! device or socket (which would block the reader or never end) are each one line.
void require_regular_file(const std::filesystem::path& path, const std::string& what);

//! `text` without a leading UTF-8 byte-order mark (which spreadsheet programs write).
std::string without_bom(std::string text);

}  // namespace brainmatch
