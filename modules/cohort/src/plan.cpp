#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/output_names.h"
#include "brainmatch/core/checksum.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "status_file.h"
#include "task_options.h"

namespace brainmatch::cohort {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json options_json(const CohortOptions& o) {
  json j = {{"surface", volume::surface_kind_name(o.surface)},
          {"smooth", o.smooth},
          {"smooth_sigma_mm", o.smooth_sigma_mm},
          {"pictures", o.pictures},
          {"levels_percent", o.levels},
          {"skull_strip", o.skull_strip},
          {"bias_correction", o.bias_correction},
          {"force_unfit_images", o.force}};
  if (o.atlases.size() > 1) j["fusion"] = o.fusion;  // (one atlas: the options hash of before fusion)
  return j;
}

// Creates OUT and writes a probe file in it (the last check before work: a folder that
// cannot be created or written, even by root on a read-only mount, is refused here).
void check_writable(const fs::path& out) {
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw InvalidInputError(out.string() + ": the output path exists and is not a folder; choose another -o");
  fs::create_directories(out, ec);
  if (ec)
    throw InvalidInputError(out.string() + ": cannot create the output folder (" + ec.message() +
                            "); choose another -o");
  const fs::path probe = out / (".brainmatch-write-test-" + std::to_string(::getpid()));
  const bool ok = static_cast<bool>(std::ofstream(probe) << "x");
  fs::remove(probe, ec);
  if (!ok) throw InvalidInputError(out.string() + ": the output folder is not writable; choose another -o");
}

}  // namespace

const char* state_name(State s) {
  switch (s) {
    case State::kComplete:
      return "complete";
    case State::kFailed:
      return "failed";
    case State::kStale:
      return "stale";
    case State::kMissing:
      return "missing";
  }
  return "missing";
}

Plan make_plan(const fs::path& input, const fs::path& out, const std::vector<std::string>& participant_labels,
               const CohortOptions& options, const std::string& command_line, const T1wQuery& query) {
  Plan p;
  p.out = fs::absolute(out).lexically_normal();
  p.input = fs::absolute(input).lexically_normal();
  p.subjects = find_subjects(input, participant_labels, query);
  p.options = options;
  if (options.atlases.empty()) throw InvalidInputError("cohort: no atlas given; give --atlas");
  p.options.atlases.clear();
  for (const auto& a : options.atlases) p.options.atlases.push_back(fs::absolute(a).lexically_normal());
  transfer_options(p.options, 1);  // validates the options before any work
  std::string crcs;
  for (const auto& a : p.options.atlases) {
    const fs::path manifest = a / "manifest.json";
    if (!fs::exists(manifest))
      throw InvalidInputError(
          manifest.string() +
          ": the atlas manifest is missing; give --atlas a folder from `brainmatch atlas build`");
    crcs += (crcs.empty() ? "" : " ") + digest_path(manifest).hex();
  }
  p.atlas_crc32 = p.options.atlases.size() == 1 ? crcs : crc32_hex(crcs);
  p.options_hash = crc32_hex(
      json({{"options", options_json(p.options)}, {"atlas_crc32", p.atlas_crc32}, {"version", version()}})
          .dump());
  p.command_line = command_line;
  check_writable(p.out);
  return p;
}

void write_plan(const Plan& p) {
  json atlas_strings = json::array();
  for (const auto& a : p.options.atlases) atlas_strings.push_back(a.string());
  json subjects = json::array();
  for (const auto& s : p.subjects)
    subjects.push_back({{"id", s.id}, {"input", s.input.string()}, {"folder", s.folder.generic_string()}});
  json j = {{"format", "brainmatch-cohort"},
            {"format_version", 1},
            {"brainmatch_version", version()},
            {"command_line", p.command_line},
            {"input", p.input.string()},
            {"atlas", p.options.atlases.front().string()},
            {"atlases", atlas_strings},
            {"atlas_manifest_crc32", p.atlas_crc32},
            {"options", options_json(p.options)},
            {"options_hash", p.options_hash},
            {"subjects", subjects}};
  write_file_atomically(p.out / "code" / "cohort.json", j.dump(2) + "\n");
  // The fields BIDS defines; the command line, options and atlases are in code/cohort.json.
  // CodeURL when the build was given one (BRAINMATCH_CODE_URL): brainmatch has no public address
  // of its own to write, and a made-up one would send users nowhere.
  json generated = {{"Name", "brainmatch"},
                    {"Version", version()},
                    {"Description", "brainmatch cohort: sulcus-graph matching of an atlas and label transfer; "
                                    "command line, options and atlases in code/cohort.json"}};
  if (!code_url().empty()) generated["CodeURL"] = code_url();
  json desc = {{"Name", "brainmatch atlas label transfer"},
               {"BIDSVersion", "1.9.0"},
               {"DatasetType", "derivative"},
               {"GeneratedBy", json::array({generated})},
               {"SourceDatasets", {{{"URL", "file://" + p.input.string()}}}}};
  write_file_atomically(p.out / "dataset_description.json", desc.dump(2) + "\n");
  write_file_atomically(p.out / ".bidsignore", bidsignore_text());
  write_file_atomically(p.out / "README",
                        "brainmatch derivatives: atlas labels transferred onto each subject's T1 by sulcus-graph\n"
                        "matching, with the white and pial surfaces, curvature, thickness, sulci and morphometry\n"
                        "tables. sub-<label>/anat/ holds the BIDS-named files; graph/, match/ and qc/ hold\n"
                        "brainmatch's own (sulcus graphs, matches, QC pictures and report); group/ the group\n"
                        "tables. The command line and options are in code/cohort.json, the methods in\n"
                        "logs/CITATION.md, the file names in brainmatch's README (Output files).\n");
  fs::create_directories(p.out / "logs");
  write_file_atomically(p.out / "logs" / "CITATION.md", methods_markdown(p));
}

Plan read_plan(const fs::path& out) {
  const fs::path path = fs::absolute(out) / "code" / "cohort.json";
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InvalidInputError(path.string() + ": no cohort plan here; run `brainmatch cohort INPUT -o " +
                            out.string() + "` first");
  Plan p;
  try {
    const json j = json::parse(in);
    if (j.at("format") != "brainmatch-cohort" || j.at("format_version") != 1)
      throw InvalidInputError(path.string() +
                              ": not a brainmatch cohort plan of format version 1; rerun the cohort");
    p.out = fs::absolute(out).lexically_normal();
    p.input = j.at("input").get<std::string>();
    p.command_line = j.at("command_line");
    if (j.contains("atlases")) {
      for (const auto& a : j.at("atlases")) p.options.atlases.emplace_back(a.get<std::string>());
    } else {
      p.options.atlases.emplace_back(j.at("atlas").get<std::string>());
    }
    p.atlas_crc32 = j.at("atlas_manifest_crc32");
    p.options_hash = j.at("options_hash");
    const json& o = j.at("options");
    const std::string surface = o.at("surface");
    if (surface != "white" && surface != "pial")
      throw InvalidInputError(path.string() + ": options.surface '" + surface +
                              "' is neither white nor pial; rerun the cohort");
    p.options.surface = volume::surface_kind_from_name(surface);
    p.options.smooth = o.at("smooth");
    p.options.smooth_sigma_mm = o.at("smooth_sigma_mm");
    p.options.pictures = o.at("pictures");
    p.options.levels = o.at("levels_percent").get<std::vector<double>>();
    p.options.skull_strip = o.at("skull_strip");
    p.options.bias_correction = o.at("bias_correction");
    p.options.force = o.at("force_unfit_images");
    if (o.contains("fusion")) p.options.fusion = o.at("fusion");
    for (const auto& s : j.at("subjects"))
      p.subjects.push_back({s.at("id"), fs::path(s.at("input").get<std::string>()),
                            fs::path(s.at("folder").get<std::string>()), ""});
  } catch (const json::exception& e) {
    throw InvalidInputError(path.string() + ": unreadable cohort plan (" + e.what() + "); rerun the cohort");
  }
  return p;
}

SubjectStatus subject_status(const Plan& plan, std::size_t index, bool verify_input) {
  const Subject& s = plan.subjects.at(index);
  SubjectStatus st;
  const fs::path dir = plan.out / s.folder;
  json j;
  if (!read_status(dir / kStatusFile, &j)) {
    st.state = State::kMissing;
    const std::string last = last_log_line(plan.out / "logs" / (s.id + ".log"));
    st.error = last.empty() ? "not run yet" : "interrupted; last log line: " + last;
    return st;
  }
  st.seconds = j.value("seconds", 0.0);
  st.peak_rss_bytes = j.value("peak_rss_bytes", 0LL);
  if (j.value("status", "") != "complete") {
    st.state = State::kFailed;
    st.error = j.value("error", "failed");
    return st;
  }
  st.state = State::kStale;
  if (j.value("options_hash", "") != plan.options_hash || j.value("brainmatch_version", "") != version()) {
    st.error = "made with other options, atlas or brainmatch version";
    return st;
  }
  if (verify_input) {
    try {
      const FileDigest d = digest_path(s.input);
      if (j.value("input_crc32", "") != d.hex() || j.value("input_bytes", -1LL) != d.bytes) {
        st.error = "the input image changed since";
        return st;
      }
    } catch (const InvalidInputError& e) {
      st.error = e.what();
      return st;
    }
  }
  for (const auto& f : j.value("files", json::array())) {
    std::error_code ec;
    const fs::path p = dir / f.at("path").get<std::string>();
    if (!fs::is_regular_file(p, ec) ||
        static_cast<long long>(fs::file_size(p, ec)) != f.at("bytes").get<long long>()) {
      st.error = p.string() + " is missing or changed";
      return st;
    }
  }
  st.state = State::kComplete;
  st.error.clear();
  return st;
}

std::vector<std::size_t> pending_subjects(const Plan& plan, bool force) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < plan.subjects.size(); ++i)
    if (force || subject_status(plan, i).state != State::kComplete) out.push_back(i);
  return out;
}

}  // namespace brainmatch::cohort
