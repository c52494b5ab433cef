#pragma once
// Helpers shared by the cohort sources: the per-subject status file, logs and TSV lines.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace brainmatch::cohort {

inline constexpr const char* kStatusFile = "brainmatch-status.json";

//! Parses a status file; false when it is absent or unreadable.
bool read_status(const std::filesystem::path& path, nlohmann::json* out);

//! The last non-empty line of a text file (at most 300 characters, tabs as spaces), or "".
std::string last_log_line(const std::filesystem::path& path);

//! One line, no tabs or newlines, for TSV cells and progress lines.
std::string one_line(const std::string& s);

//! The tab-separated cells of a TSV line (a trailing tab gives a trailing empty cell).
std::vector<std::string> split_tabs(const std::string& line);

}  // namespace brainmatch::cohort
