#!/usr/bin/env bash
# Command-line behaviour on bad input: for each case `brainmatch surface BAD -o OUTDIR` must
# exit non-zero, print exactly one line on stderr, starting with "brainmatch: error:" and
# naming the input file, and must not create OUTDIR.
#
# Usage: bad_input.sh /path/to/brainmatch [/usr/bin/python3]   (python with numpy + nibabel)
set -u

if [[ $# -lt 1 ]]; then
  echo "usage: $0 BRAINMATCH [PYTHON3]" >&2
  exit 2
fi
BM=$1
PY=${2:-/usr/bin/python3}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/brainmatch_bad_input.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

# The bad files.
"$PY" - "$WORK" <<'EOF' || { echo "FAIL: could not make the test files with $PY"; exit 1; }
import gzip, os, struct, sys
import numpy as np
import nibabel as nib

work = sys.argv[1]
eye = np.eye(4)
rng = np.random.default_rng(7)

def save(data, name, affine=eye):
    nib.save(nib.Nifti1Image(data, affine), os.path.join(work, name))

# A small valid brain-like image: a sphere of 100 in 70^3 (343000 voxels, 1.3 MB as float).
n = 70
x, y, z = np.mgrid[:n, :n, :n] - (n - 1) / 2.0
save(np.where(x * x + y * y + z * z < 25.0 ** 2, 100, 0).astype(np.uint8), "valid.nii.gz")

with open(os.path.join(work, "text.nii.gz"), "w") as f:
    f.write("This is a text file, not an image.\n" * 40)
with open(os.path.join(work, "random.dat"), "wb") as f:
    f.write(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())

# Truncated gzip: cut in the middle of the (incompressible) voxel data.
save(rng.random((32, 32, 32), dtype=np.float32), "full.nii.gz")
with open(os.path.join(work, "full.nii.gz"), "rb") as f:
    data = f.read()
with open(os.path.join(work, "truncated.nii.gz"), "wb") as f:
    f.write(data[: len(data) // 2])

save(rng.random((16, 16), dtype=np.float32), "slice2d.nii.gz")
save(rng.random((8, 8, 8, 3), dtype=np.float32), "four_d.nii.gz")
save(np.full((10, 10, 10), 5.0, dtype=np.float32), "constant.nii.gz")
nan = rng.random((10, 10, 10), dtype=np.float32)
nan[3, 4, 5] = np.nan
save(nan, "nan.nii.gz")

# Zero spacing: nibabel rewrites pixdim from the affine, so patch pixdim[1] in the bytes.
save(rng.random((10, 10, 10), dtype=np.float32), "zero_spacing.nii")
with open(os.path.join(work, "zero_spacing.nii"), "r+b") as f:
    f.seek(80)
    f.write(struct.pack("<f", 0.0))
EOF

failures=0
report() {  # name, problem ("" = ok), stderr file
  if [[ -z $2 ]]; then
    echo "ok    $1"
  else
    echo "FAIL  $1: $2"
    sed 's/^/      stderr: /' "$3"
    failures=$((failures + 1))
  fi
}

# check NAME INPUT [EXTRA OPTIONS...]
check() {
  local name=$1 input=$2
  shift 2
  local out="$WORK/out_$name" err="$WORK/$name.stderr"
  "$BM" surface "$input" -o "$out" "$@" >/dev/null 2>"$err"
  local rc=$? problem=""
  local lines
  lines=$(wc -l <"$err")
  if [[ $rc -eq 0 ]]; then
    problem="exit code 0"
  elif [[ $lines -ne 1 ]]; then
    problem="stderr has $lines lines, not 1"
  elif ! head -n 1 "$err" | grep -q '^brainmatch: error:'; then
    problem="stderr does not start with 'brainmatch: error:'"
  elif ! grep -qF -- "$input" "$err"; then
    problem="stderr does not name $input"
  elif [[ -e $out ]]; then
    problem="the output folder was created"
  fi
  report "$name" "$problem" "$err"
}

check missing_file       "$WORK/no_such_file.nii.gz"
check text_as_nifti      "$WORK/text.nii.gz"
check random_bytes       "$WORK/random.dat"
check truncated_gzip     "$WORK/truncated.nii.gz"
check two_d              "$WORK/slice2d.nii.gz"
check four_d_no_volume   "$WORK/four_d.nii.gz"
check constant           "$WORK/constant.nii.gz"
check nan_voxel          "$WORK/nan.nii.gz"
check zero_spacing       "$WORK/zero_spacing.nii"
check memory_budget      "$WORK/valid.nii.gz" --max-memory-gb 0.001

# A bad option: non-zero exit, one error line, no output folder.
out="$WORK/out_bad_levels" err="$WORK/bad_levels.stderr"
"$BM" surface "$WORK/valid.nii.gz" -o "$out" --levels 50,100 >/dev/null 2>"$err"
rc=$? problem=""
if [[ $rc -eq 0 ]]; then
  problem="exit code 0"
elif [[ $(wc -l <"$err") -ne 1 ]] || ! grep -q '^brainmatch: error:.*--levels' "$err"; then
  problem="stderr is not one 'brainmatch: error: ... --levels ...' line"
elif [[ -e $out ]]; then
  problem="the output folder was created"
fi
report bad_levels_option "$problem" "$err"

# Command-line mistakes: exit 2, one 'brainmatch: error:' line naming what is wrong.
# cli_check NAME PATTERN ARGS...
cli_check() {
  local name=$1 pattern=$2
  shift 2
  local err="$WORK/$name.stderr" problem=""
  "$BM" "$@" >/dev/null 2>"$err"
  local rc=$?
  if [[ $rc -ne 2 ]]; then
    problem="exit code $rc, expected 2"
  elif [[ $(wc -l <"$err") -ne 1 ]]; then
    problem="stderr has $(wc -l <"$err") lines, not 1"
  elif ! grep -qE -- "^brainmatch: error: $pattern" "$err"; then
    problem="stderr does not match '$pattern'"
  fi
  report "$name" "$problem" "$err"
}
cli_check no_command        'no command given'
cli_check unknown_command   "unknown command 'frobnicate'" frobnicate
cli_check missing_argument  'transfer: IMAGE is required' transfer
cli_check unknown_option    'transfer: unknown option --bogus' transfer "$WORK/valid.nii.gz" --bogus 1
cli_check unconvertible     'surface: .*--threads' surface "$WORK/valid.nii.gz" -o "$WORK/out_cli" --threads abc
cli_check extra_arguments   'cohort: unexpected arguments: b c' cohort a b c
cli_check nested_missing    'atlas build: --t1 is required' atlas build
cli_check nested_unknown    "atlas: unknown command 'frob'" atlas frob
[[ -e $WORK/out_cli ]] && report cli_no_output "the output folder was created" /dev/null

if [[ $failures -gt 0 ]]; then
  echo "$failures case(s) failed"
  exit 1
fi
echo "all bad-input cases passed"
