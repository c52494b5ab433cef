#pragma once
//! \file The subjects of a cohort: from a BIDS dataset or from a TSV list.
#include <filesystem>
#include <string>
#include <vector>

namespace brainmatch::cohort {

//! One unit of work: one T1w image and where its outputs go.
struct Subject {
  std::string id;                //!< unique key: "sub-01", or "sub-01_ses-1" with sessions
  std::filesystem::path input;   //!< absolute path of the T1 (file, or a DICOM folder from a TSV)
  std::filesystem::path folder;  //!< output folder relative to OUT: sub-01 or sub-01/ses-1
};

//! The subjects of INPUT, sorted by id: a folder is read as a BIDS dataset
//! (sub-*/[ses-*/]anat/*_T1w.nii[.gz], exactly one T1w per subject and session), a file as a
//! TSV list with columns `subject_id` and `path` (paths relative to the TSV's folder; ids with
//! or without the `sub-` prefix, BIDS labels: letters and digits). `participant_labels`
//! (with or without `sub-`), when not empty, keeps only those subjects.
//! Every problem is an InvalidInputError naming the file and what to do, raised before any
//! work: no T1w in the dataset or in one subject, several T1w for one subject and session,
//! missing columns, empty or missing paths, invalid or duplicate ids, unknown participant
//! labels.
std::vector<Subject> find_subjects(const std::filesystem::path& input,
                                   const std::vector<std::string>& participant_labels = {});

}  // namespace brainmatch::cohort
