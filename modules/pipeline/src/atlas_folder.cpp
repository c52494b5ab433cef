// The atlas folder: build_atlas() writes it (manifest last), load_atlas() reads it back.
#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "atlas_files.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/checksum.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/resample.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json file_digest(const fs::path& p) {
  const FileDigest d = digest_path(p);
  return {{"path", fs::absolute(p).string()}, {"bytes", d.bytes}, {"crc32", d.hex()}};
}

bool same_grid(const volume::VolumeGeometry& a, const volume::VolumeGeometry& b) {
  return a.size == b.size && (a.voxel_to_ras - b.voxel_to_ras).cwiseAbs().maxCoeff() < 1e-3;
}

// Erodes `in` (0/1) along one axis by `r` voxels: a voxel stays when all within r do.
std::vector<std::uint8_t> erode_axis(const std::vector<std::uint8_t>& in, const std::array<int, 3>& n, int axis,
                                     int r) {
  std::vector<std::uint8_t> out(in.size(), 0);
  const std::size_t stride[3] = {1, static_cast<std::size_t>(n[0]), static_cast<std::size_t>(n[0]) * n[1]};
  const int len = n[axis];
  const int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
  for (int b = 0; b < n[o2]; ++b)
    for (int a = 0; a < n[o1]; ++a) {
      const std::size_t base = a * stride[o1] + b * stride[o2];
      int run = 0;  // labelled voxels in a row ending at i
      std::vector<int> runs(len);
      for (int i = 0; i < len; ++i) {
        run = in[base + i * stride[axis]] ? run + 1 : 0;
        runs[i] = run;
      }
      for (int i = r; i + r < len; ++i)
        if (runs[i + r] >= 2 * r + 1) out[base + i * stride[axis]] = 1;
    }
  return out;
}

// The label map holds labels: whole numbers, 0 (background) or more, each with an entry in the
// LUT. A float map (0.5, 1.25, ...) would be rounded into other labels; a negative or unnamed
// one would be carried to patients without a name.
void check_label_values(const volume::Volume& labels, const fs::path& labels_path, const std::set<int>& known,
                        const fs::path& lut_path) {
  std::set<int> present;
  for (const float v : labels.voxels) {
    if (v < 0 || v != std::floor(v) || v > 1e9f)
      throw InvalidInputError(labels_path.string() + ": holds the value " + std::to_string(v) +
                              ", not a label (labels are whole numbers, 0 for background or more); give an "
                              "integer label map");
    if (v != 0) present.insert(static_cast<int>(v));
  }
  for (const int l : present)
    if (!known.count(l))
      throw InvalidInputError(lut_path.string() + ": label " + std::to_string(l) + " of " + labels_path.string() +
                              " has no entry; add it to the LUT (or remove it from the label map)");
}

}  // namespace

double label_interior_share(const volume::Volume& labels) {
  const auto& n = labels.geometry.size;
  std::vector<std::uint8_t> in(labels.voxels.size());
  std::size_t count = 0;
  for (std::size_t q = 0; q < in.size(); ++q) {
    in[q] = labels.voxels[q] != 0 ? 1 : 0;
    count += in[q];
  }
  if (count == 0) return 0;
  const Eigen::Vector3d sp = labels.geometry.spacing();
  std::vector<std::uint8_t> e = in;
  for (int axis = 0; axis < 3; ++axis)
    e = erode_axis(e, n, axis, std::max(1, static_cast<int>(std::lround(2.0 / sp[axis]))));
  std::size_t interior = 0;
  for (auto v : e) interior += v;
  return static_cast<double>(interior) / static_cast<double>(count);
}

void build_atlas(const fs::path& t1, const fs::path& labels_path, const fs::path& lut_path,
                 const fs::path& out, const AtlasBuildOptions& o, const std::string& command_line) {
  o.segment.validate();
  check_output_folder(out);
  const auto lut = read_lut(lut_path);
  // Read as volume 0 so that a 4-D map is named here: atlas build has no --volume to choose one.
  volume::ReadOptions label_read;
  label_read.volume_index = 0;
  volume::VolumeInfo label_info;
  const volume::Volume labels = volume::read_volume(labels_path, label_read, &label_info);
  if (label_info.volumes_in_file > 1)
    throw InvalidInputError(labels_path.string() + ": a 4-D image of " + std::to_string(label_info.volumes_in_file) +
                            " volumes; give a 3-D label map (one label per voxel)");
  // Both read before any work, so that a label map on another grid fails at once.
  const volume::Volume image = volume::read_volume(t1, o.segment.surface.read);
  if (!same_grid(labels.geometry, image.geometry)) {
    throw InvalidInputError(
        labels_path.string() +
        ": the label map's grid (size or voxel-to-world matrix) differs from the atlas T1's; "
        "resample it onto the T1 grid first");
  }
  std::set<int> known;
  for (const auto& e : lut) known.insert(e.index);
  check_label_values(labels, labels_path, known, lut_path);
  for (int l : o.volume_labels) {
    if (!known.count(l))
      throw InvalidInputError(lut_path.string() + ": volume label " + std::to_string(l) +
                              " has no entry; list only labels of the LUT");
  }
  const double interior = label_interior_share(labels);
  using Kind = AtlasBuildOptions::LabelKind;
  const bool volume_atlas =
      o.label_kind == Kind::kVolume || (o.label_kind == Kind::kAuto && interior >= kVolumeAtlasInteriorShare);
  std::set<int> volume_labels(o.volume_labels.begin(), o.volume_labels.end());
  if (volume_atlas) {
    for (const auto& e : lut)
      if (e.index != 0) volume_labels.insert(e.index);
  }
  volume::Volume brain_image;  // bias-corrected, zero outside the brain: the intensity pairs' atlas side
  const SegmentResult seg = run_segment(t1, o.segment, &brain_image);
  write_segment_outputs(out, seg, o.segment, command_line);
  const fs::path brain_image_path = output_names(out, seg.surface).brain_image();
  volume::write_nifti(brain_image_path, brain_image, volume::NiftiType::kFloat32);
  const auto& m0 = seg.surface.hierarchy.levels[0].mesh;
  const auto vertex_labels =
      transfer::sample_vertex_labels(m0, seg.segmentation.levels[0].curvature.normals, labels, o.sampling);
  transfer::PaintOptions ribbon;
  // Coverage is measured on the core of the ribbon (4 mm of the white surface), whatever
  // width transfer paints: it only tells a whole-cortex parcellation from a partial atlas.
  ribbon.ribbon_mm = 4.0;
  ribbon.ribbon_low = volume::ribbon_floor(seg.surface.isovalue);
  ribbon.ribbon_high = seg.surface.isovalue.white;
  const double coverage = transfer::ribbon_coverage(image, m0, labels, ribbon);
  volume::write_nifti(out / "labels.nii.gz", labels, label_type(labels));
  write_file_atomically(out / "lut.tsv", lut_to_tsv(lut));
  const std::string label_set = atlas_label_set(o.label_set, lut_path);
  mesh::write_gifti(output_names(out, seg.surface).surface_labels(label_set),
                    label_gifti(vertex_labels, lut, "atlas label (sampled across the ribbon)", seg.surface.structure));
  int unknown = 0;
  for (float v : labels.voxels) unknown += v != 0 && !known.count(static_cast<int>(std::lround(v))) ? 1 : 0;
  json manifest = {
      {"format", "brainmatch-atlas"},
      {"format_version", kAtlasFormatVersion},
      {"brainmatch_version", version()},
      {"command_line", command_line},
      {"levels", seg.surface.hierarchy.levels.size()},
      {"inputs",
       {{"t1", file_digest(t1)}, {"labels", file_digest(labels_path)}, {"lut", file_digest(lut_path)}}},
      {"options",
       {{"level_fractions", o.segment.surface.hierarchy.fractions},
        {"ribbon_sampling_mm", {o.sampling.inner_mm, o.sampling.outer_mm, o.sampling.step_mm}},
        {"min_sulcus_area_mm2", o.segment.segment.min_sulcus_area_mm2},
        {"graph_steps", o.segment.segment.graph_steps},
        {"graph_gap_mm", o.segment.segment.graph_gap_mm},
        {"merge_touching_mm", o.segment.segment.merge_touching_mm},
        {"min_sulcus_depth_mm", o.segment.segment.min_sulcus_depth_mm}}},
      {"label_voxels_without_lut_entry", unknown},
      {"ribbon_coverage", coverage},
      {"label_kind", volume_atlas ? "volume" : "surface"},
      {"label_set", label_set},
      {"midsagittal_plane",
       {{"normal",
         {seg.surface.midsagittal.plane.normal.x(), seg.surface.midsagittal.plane.normal.y(),
          seg.surface.midsagittal.plane.normal.z()}},
        {"offset_mm", seg.surface.midsagittal.plane.offset},
        {"symmetry_correlation", seg.surface.midsagittal.correlation}}},
      {"label_kind_decision", o.label_kind == Kind::kAuto ? "auto" : "given"},
      {"label_interior_share", interior},
      {"brain_image", fs::relative(brain_image_path, out).generic_string()},
      {"volume_labels", volume_labels}};
  // Every file of the atlas with its size and CRC-32, so that load_atlas() can tell a file
  // changed since the build (it checks the ones it reads).
  const auto write_manifest = [&] {
    std::vector<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(out))
      if (e.is_regular_file() && e.path().filename() != "manifest.json")
        files.push_back(fs::relative(e.path(), out).generic_string());
    std::sort(files.begin(), files.end());
    json digests = json::object();
    for (const auto& f : files) {
      const FileDigest d = digest_path(out / f);
      digests[f] = {{"bytes", d.bytes}, {"crc32", d.hex()}};
    }
    manifest["files"] = digests;
    // The manifest is written last: an atlas folder without one is incomplete.
    write_file_atomically(out / "manifest.json", manifest.dump(2) + "\n");
  };
  write_manifest();
  // The vote's shortcut, from the atlas as transfer loads it (float32 vertices, the sides from
  // the manifest's plane); the manifest is written again with it (without it, the atlas is
  // still whole: the vote searches every vertex).
  const Atlas loaded = load_atlas(out);
  const int shortcut_k = transfer::SurfaceTransferOptions{}.parcellation_neighbours;
  const double voter_spacing = transfer::SurfaceTransferOptions{}.parcellation_voter_spacing_mm;
  const transfer::VoteShortcut shortcut =
      transfer::vote_shortcut(loaded.meshes[0], loaded.vertex_labels, loaded.vertex_side, shortcut_k,
                              o.segment.surface.threads, voter_spacing);
  mesh::GiftiFile g;
  g.metadata["Description"] =
      "brainmatch vote shortcut: per level-0 vertex that votes (the vertices spread " +
      json(voter_spacing).dump() + " mm apart), the distance of its " + std::to_string(shortcut_k) +
      " nearest voters (reach) and of the nearest voter of another label (gap), mm; 0 where it does not vote";
  for (const auto* values : {&shortcut.reach, &shortcut.gap}) {
    mesh::GiftiArray a;
    a.intent = "NIFTI_INTENT_SHAPE";
    a.rows = static_cast<int>(values->size());
    a.floats = *values;
    a.metadata["Name"] = values == &shortcut.reach ? "reach_mm" : "gap_mm";
    g.arrays.push_back(std::move(a));
  }
  mesh::set_structure(g, seg.surface.structure);
  mesh::write_gifti(out / kVoteShortcutFile, g);
  manifest["vote_shortcut_neighbours"] = shortcut_k;
  manifest["vote_shortcut_voter_spacing_mm"] = voter_spacing;
  write_manifest();
}

// The manifest of an atlas folder, checked for the format and version.
json read_atlas_manifest(const fs::path& dir) {
  const fs::path mpath = dir / "manifest.json";
  json manifest;
  try {
    manifest = json::parse(read_text(mpath, "the atlas manifest"));
  } catch (const json::exception&) {
    throw InvalidInputError(mpath.string() +
                            ": not valid JSON; rebuild the atlas with `brainmatch atlas build`");
  }
  const auto field = [&manifest](const char* key) -> const json* {
    const auto it = manifest.find(key);  // end() for anything but an object
    return it == manifest.end() ? nullptr : &*it;
  };
  const json* format = field("format");
  const json* version = field("format_version");
  const bool is_atlas = format != nullptr && format->is_string() && format->get<std::string>() == "brainmatch-atlas";
  const bool same_version =
      version != nullptr && version->is_number_integer() && version->get<long long>() == kAtlasFormatVersion;
  if (!is_atlas || !same_version) {
    throw InvalidInputError(mpath.string() + ": " +
                            (is_atlas ? "atlas format version " + (version ? version->dump() : std::string("missing"))
                                      : std::string("not a brainmatch atlas manifest")) +
                            ", this brainmatch reads version " + std::to_string(kAtlasFormatVersion) +
                            "; rebuild the atlas with `brainmatch atlas build`");
  }
  return manifest;
}

namespace {

// The manifest's field `key` as a number in [lo, hi]; InvalidInputError naming the file and
// the field when it is missing, not a number or out of range.
double manifest_number(const json& manifest, const fs::path& dir, const char* key, double lo, double hi,
                       bool integer) {
  const auto it = manifest.find(key);
  const bool ok = it != manifest.end() && (integer ? it->is_number_integer() : it->is_number()) &&
                  it->get<double>() >= lo && it->get<double>() <= hi;
  if (!ok) {
    const std::string what = it == manifest.end()
                                 ? std::string("missing")
                                 : std::string("not ") + (integer ? "an integer" : "a number") + " in [" +
                                       json(lo).dump() + ", " + json(hi).dump() + "]: " + it->dump();
    throw InvalidInputError((dir / "manifest.json").string() + ": `" + key + "` is " + what +
                            "; rebuild the atlas with `brainmatch atlas build`");
  }
  return it->get<double>();
}

}  // namespace

namespace {

// The files load_atlas() reads, checked against the manifest's record of the build (an atlas
// built before the record carries none and is not checked).
void verify_atlas_files(const fs::path& dir, const json& manifest, int levels, const std::string& label_set) {
  if (!manifest.contains("files")) return;
  const json& files = manifest.at("files");
  const fs::path mpath = dir / "manifest.json";
  if (!files.is_object()) throw InvalidInputError(mpath.string() + ": `files` is not an object; rebuild the atlas");
  OutputNames names = stored_names(dir, "rebuild the atlas with `brainmatch atlas build`");
  names.dir = "";  // paths relative to the folder, as the manifest records them
  std::vector<std::string> read = {names.surface_labels(label_set).generic_string(), "labels.nii.gz", "lut.tsv",
                                   "run.json"};
  for (int k = 0; k < levels; ++k) {
    const auto K = static_cast<std::size_t>(k);
    read.push_back(names.surface_level(K).generic_string());
    read.push_back(names.sulci(K).generic_string());
    read.push_back("graph/level-" + std::to_string(k) + ".json");
  }
  if (manifest.contains("vote_shortcut_neighbours")) read.push_back(kVoteShortcutFile);
  if (manifest.contains("brain_image") && manifest.at("brain_image").is_string())
    read.push_back(manifest.at("brain_image").get<std::string>());
  for (const auto& f : read) {
    const fs::path path = dir / f;
    if (!files.contains(f))
      throw InvalidInputError(mpath.string() + ": no checksum for " + f + "; rebuild the atlas");
    if (!fs::exists(path)) throw InvalidInputError(path.string() + ": missing from the atlas; rebuild it");
    const json& want = files.at(f);
    const FileDigest d = digest_path(path);
    try {
      if (d.bytes != want.at("bytes").get<long long>() || d.hex() != want.at("crc32").get<std::string>())
        throw InvalidInputError(path.string() + ": changed since the atlas was built (" + std::to_string(d.bytes) +
                                " bytes, CRC-32 " + d.hex() + "; the manifest records " +
                                std::to_string(want.at("bytes").get<long long>()) + " bytes, " +
                                want.at("crc32").get<std::string>() + "); rebuild the atlas or restore the file");
    } catch (const json::exception&) {
      throw InvalidInputError(mpath.string() + ": the checksum of " + f + " is malformed; rebuild the atlas");
    }
  }
}

}  // namespace

std::string atlas_label_set(const std::string& given, const fs::path& lut) {
  if (!given.empty()) {
    if (bids_label(given) != given)
      throw InvalidInputError("--label-set '" + given + "': use letters and digits only (a BIDS label, e.g. AAL)");
    if (given == "curvclass" || given == "sulci" || given == "gyri" || given == "brain" || given.size() > 40)
      throw InvalidInputError("--label-set '" + given +
                              "': taken by brainmatch's own files (curvclass, sulci, gyri, brain) or longer than 40 "
                              "characters; choose another name");
    return given;
  }
  const std::string name = lut.filename().string();
  std::string label = bids_label(name.substr(0, name.find('.'))).substr(0, 40);
  if (label.empty() || label == "curvclass" || label == "sulci" || label == "gyri" || label == "brain")
    label = "atlas" + label;
  return label;
}

AtlasManifest check_atlas_manifest(const fs::path& dir) {
  AtlasManifest m;
  const json manifest = read_atlas_manifest(dir);
  m.levels = static_cast<int>(manifest_number(manifest, dir, "levels", 1, 64, true));
  const auto ls = manifest.find("label_set");
  if (ls == manifest.end() || !ls->is_string() || ls->get<std::string>().empty() ||
      bids_label(ls->get<std::string>()) != ls->get<std::string>())
    throw InvalidInputError((dir / "manifest.json").string() +
                            ": `label_set` is missing or not letters and digits; rebuild the atlas");
  m.label_set = ls->get<std::string>();
  verify_atlas_files(dir, manifest, m.levels, m.label_set);
  m.ribbon_coverage =
      manifest.contains("ribbon_coverage") ? manifest_number(manifest, dir, "ribbon_coverage", 0, 1, false) : 1.0;
  try {
    if (manifest.contains("label_kind") && manifest.at("label_kind").is_string())
      m.label_kind = manifest.at("label_kind").get<std::string>();
    if (manifest.contains("volume_labels"))
      m.volume_labels = manifest.at("volume_labels").get<std::set<int>>();
  } catch (const json::exception&) {
    throw InvalidInputError((dir / "manifest.json").string() +
                            ": volume_labels is not a list of integers; rebuild the atlas");
  }
  if (manifest.contains("vote_shortcut_neighbours"))
    m.vote_shortcut_neighbours =
        static_cast<int>(manifest_number(manifest, dir, "vote_shortcut_neighbours", 1, 100000, true));
  if (manifest.contains("vote_shortcut_voter_spacing_mm"))
    m.vote_shortcut_voter_spacing_mm =
        manifest_number(manifest, dir, "vote_shortcut_voter_spacing_mm", 0, 1000, false);
  if (const auto it = manifest.find("brain_image"); it != manifest.end()) {
    const fs::path rel = it->is_string() ? fs::path(it->get<std::string>()) : fs::path();
    if (rel.empty() || rel.is_absolute() || rel.lexically_normal().string().rfind("..", 0) == 0)
      throw InvalidInputError((dir / "manifest.json").string() +
                              ": `brain_image` is not a path inside the atlas folder; rebuild the atlas");
    m.brain_image = rel.generic_string();
  }
  // Atlases built before the hemisphere split have no plane: their vote ignores hemispheres.
  if (const auto it = manifest.find("midsagittal_plane"); it != manifest.end()) {
    const auto bad = [&dir] {
      return InvalidInputError((dir / "manifest.json").string() +
                               ": `midsagittal_plane` needs a unit `normal` of three numbers and `offset_mm`; "
                               "rebuild the atlas");
    };
    if (!it->is_object() || !it->contains("normal") || !it->contains("offset_mm")) throw bad();
    const json& n = it->at("normal");
    const json& d = it->at("offset_mm");
    if (!n.is_array() || n.size() != 3 || !d.is_number()) throw bad();
    hemisphere::Plane plane;
    for (int i = 0; i < 3; ++i) {
      if (!n[static_cast<std::size_t>(i)].is_number()) throw bad();
      plane.normal[i] = n[static_cast<std::size_t>(i)].get<double>();
    }
    plane.offset = d.get<double>();
    if (!plane.normal.allFinite() || !std::isfinite(plane.offset) || std::abs(plane.normal.norm() - 1.0) > 1e-3)
      throw bad();
    m.midsagittal = plane;
  }
  return m;
}

Atlas load_atlas(const fs::path& dir) {
  Atlas a;
  a.dir = dir;
  const AtlasManifest m = check_atlas_manifest(dir);
  const int levels = m.levels;
  a.ribbon_coverage = m.ribbon_coverage;
  a.label_kind = m.label_kind;
  a.volume_labels = m.volume_labels;
  a.label_set = m.label_set;
  a.segmentation.levels.resize(static_cast<std::size_t>(levels));
  for (int k = 0; k < levels; ++k) {
    StoredLevel stored = load_stored_level(dir, k, "rebuild the atlas with `brainmatch atlas build`");
    a.meshes.push_back(std::move(stored.mesh));
    a.segmentation.levels[k] = std::move(stored.level);
  }
  check_stored_parents(dir, a.segmentation.levels, "rebuild the atlas with `brainmatch atlas build`");
  const fs::path vl = stored_names(dir, "rebuild the atlas").surface_labels(a.label_set);
  if (!fs::exists(vl)) throw InvalidInputError(vl.string() + ": missing from the atlas; rebuild it");
  const auto vf = mesh::read_gifti(vl);
  if (vf.arrays.empty() || vf.arrays[0].is_float || vf.arrays[0].ints.size() != a.meshes[0].vertices.size())
    throw InvalidInputError(vl.string() +
                            ": does not hold one integer label per level-0 vertex; rebuild the atlas");
  a.vertex_labels.assign(vf.arrays[0].ints.begin(), vf.arrays[0].ints.end());
  const fs::path lv = dir / "labels.nii.gz";
  if (!fs::exists(lv)) throw InvalidInputError(lv.string() + ": missing from the atlas; rebuild it");
  // Kept cropped to its labelled box (and a voxel): every reader of an atlas's labels counts
  // the voxels beyond its grid as unlabelled. OASIS-01's DKT31 map: 13.3 of its 41.9 MB, Colin27's AAL
  // map 15.9 of 28.4.
  a.labels = volume::crop_to_nonzero(volume::read_volume(lv), 1);
  a.lut = read_lut(dir / "lut.tsv");
  if (!m.brain_image.empty()) a.brain_image = volume::read_volume(dir / m.brain_image);
  // The isovalues its segment run chose (run.json's "isovalue"), when it records them.
  try {
    const json run = json::parse(read_text(dir / "run.json", "the atlas's run record"));
    const auto iso = run.find("isovalue");
    if (iso != run.end() && iso->is_object() && iso->contains("pial") && iso->contains("white") &&
        iso->at("pial").is_number() && iso->at("white").is_number() &&
        iso->at("pial").get<double>() < iso->at("white").get<double>()) {
      a.pial_isovalue = iso->at("pial").get<double>();
      a.white_isovalue = iso->at("white").get<double>();
    }
  } catch (const json::exception&) {
    throw InvalidInputError((dir / "run.json").string() + ": not valid JSON; rebuild the atlas");
  }
  if (m.midsagittal) {
    a.midsagittal = *m.midsagittal;
    a.vertex_side = hemisphere::vertex_sides(hemisphere::split_hemispheres(a.meshes[0], *m.midsagittal),
                                             a.meshes[0].vertex_count());
  }
  if (m.vote_shortcut_neighbours > 0) {
    const fs::path sp = dir / kVoteShortcutFile;
    const auto sf = mesh::read_gifti(sp);
    const std::size_t n = a.meshes[0].vertices.size();
    if (sf.arrays.size() != 2 || !sf.arrays[0].is_float || !sf.arrays[1].is_float ||
        sf.arrays[0].floats.size() != n || sf.arrays[1].floats.size() != n)
      throw InvalidInputError(
          sp.string() +
          ": does not hold two float arrays of one value per level-0 vertex; rebuild the atlas");
    a.vote_shortcut.neighbours = m.vote_shortcut_neighbours;
    a.vote_shortcut.voter_spacing_mm = m.vote_shortcut_voter_spacing_mm;
    if (m.vote_shortcut_voter_spacing_mm > 0)  // found once here, in the loading thread
      a.vote_shortcut.voters =
          transfer::spread_voters(a.meshes[0].vertices, m.vote_shortcut_voter_spacing_mm);
    a.vote_shortcut.reach = sf.arrays[0].floats;
    a.vote_shortcut.gap = sf.arrays[1].floats;
    if (!a.vote_shortcut.voters.empty())  // the vote's trees too, in the loading thread
      a.vote_shortcut.trees = transfer::voter_trees(a.meshes[0], a.vote_shortcut.voters, a.vertex_side);
  }
  return a;
}

void prepare_atlas_image(Atlas* atlas, const volume::SmoothOptions& smooth) {
  if (atlas->brain_image.voxels.empty() || atlas->image) return;
  atlas->image = std::make_shared<const volume::GradientSampler>(volume::smooth(atlas->brain_image, smooth));
  atlas->brain_image = volume::Volume{};
}

}  // namespace brainmatch::pipeline
