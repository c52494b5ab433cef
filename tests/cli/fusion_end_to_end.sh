#!/usr/bin/env bash
# Multi-atlas transfer on phantoms with known answers. Two right atlases (the patient's anatomy
# undeformed, and deformed by 4 mm on another grid) and one wrong one (the undeformed anatomy
# with sulci 3 and 7 swapped) are fused onto the anatomy deformed by 8 mm on an oblique grid:
# the wrong atlas alone gets sulci 3 and 7 wrong, the fusion gets them right. Also: two copies
# of one atlas give exactly the single-atlas labels; the same bytes with 1 and 2 threads for
# three atlases, and with or without the malloc tunables; --atlas-list (with a UTF-8 byte-order
# mark) equals repeated --atlas; atlases with different label tables are refused with one line
# and nothing written.
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$BM" phantom -o "$work/a" --seed 3 --sulci 16 2>/dev/null
"$BM" phantom -o "$work/a2" --seed 3 --sulci 16 --deform-mm 4 --spacing 1.4,1.4,1.4 --noise 0.02 2>/dev/null
"$BM" phantom -o "$work/b" --seed 3 --sulci 16 --deform-mm 8 --spacing 1.3,1.5,1.8 --oblique-deg 20 --noise 0.03 2>/dev/null
printf 'index\tname\tcolor\n' > "$work/lut.tsv"
for i in $(seq 1 16); do printf '%d\tsulcus-%d\t#%02x8040\n' "$i" "$i" $((i * 12)) >> "$work/lut.tsv"; done
"$PY" - "$work" <<'PYEOF'
import sys, numpy as np, nibabel as nib
w = sys.argv[1]
img = nib.load(f"{w}/a/labels.nii.gz")
L = np.asarray(img.dataobj).astype(np.int16)
S = L.copy(); S[L == 3] = 7; S[L == 7] = 3
nib.save(nib.Nifti1Image(S, img.affine, img.header), f"{w}/swapped-labels.nii.gz")
PYEOF
"$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/a/labels.nii.gz" --lut "$work/lut.tsv" -o "$work/right1" 2>/dev/null
"$BM" atlas build --t1 "$work/a2/t1.nii.gz" --labels "$work/a2/labels.nii.gz" --lut "$work/lut.tsv" -o "$work/right2" 2>/dev/null
"$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/swapped-labels.nii.gz" --lut "$work/lut.tsv" -o "$work/wrong" 2>/dev/null
P="$work/b/t1.nii.gz"
"$BM" transfer "$P" --atlas "$work/wrong" -o "$work/wrong-alone" --no-pictures 2>/dev/null
"$BM" transfer "$P" --atlas "$work/right1" -o "$work/single" --no-pictures 2>/dev/null
"$BM" transfer "$P" --atlas "$work/right1" --atlas "$work/right1" -o "$work/twice" --no-pictures 2>/dev/null
"$BM" transfer "$P" --atlas "$work/right1" --atlas "$work/right2" --atlas "$work/wrong" -o "$work/fused1" --no-pictures --threads 1 2>/dev/null
printf '\xef\xbb\xbf# three atlases\nright1\n\nright2\nwrong\n' > "$work/atlases.txt"
"$BM" transfer "$P" --atlas-list "$work/atlases.txt" -o "$work/fused2" --no-pictures --threads 2 2>/dev/null
# The same bytes without the malloc tunables (malloc_tuning.h): only the speed changes.
BRAINMATCH_MALLOC_TUNING=0 "$BM" transfer "$P" --atlas-list "$work/atlases.txt" -o "$work/fused3" --no-pictures --threads 2 2>/dev/null
for f in anat/sub-t1_desc-lut_dseg.nii.gz anat/sub-t1_desc-lutconfidence_probseg.nii.gz anat/sub-t1_desc-lut_dseg.label.gii \
    anat/sub-t1_desc-lutconfidence_probseg.shape.gii anat/sub-t1_desc-lut_stats.tsv match/atlas-3/level-0.tsv; do
  cmp "$work/fused1/$f" "$work/fused2/$f"
  cmp "$work/fused2/$f" "$work/fused3/$f"
done
"$PY" - "$work" <<'PYEOF'
import json, sys
w = sys.argv[1]
tuned, off = (json.load(open(f"{w}/{r}/run.json"))["malloc"] for r in ("fused2", "fused3"))
print("malloc:", tuned, "/", off)
assert off == "mallopt only (no huge pages): BRAINMATCH_MALLOC_TUNING=0", off
# Run again with the tunables, unless this build is a sanitizer's (which keeps its own allocator).
assert tuned.startswith("glibc.malloc tunables: glibc.malloc.hugetlb=1") or tuned.endswith("a sanitizer build"), tuned
PYEOF
for f in anat/sub-t1_desc-lut_dseg.nii.gz anat/sub-t1_desc-lut_dseg.label.gii; do cmp "$work/single/$f" "$work/twice/$f"; done
"$PY" - "$work" <<'PYEOF'
import csv, json, sys
import nibabel as nib, numpy as np
w = sys.argv[1]
T = np.asarray(nib.load(f"{w}/b/labels.nii.gz").dataobj).astype(int)
def dice(run, l):
    A = np.asarray(nib.load(f"{w}/{run}/anat/sub-t1_desc-lut_dseg.nii.gz").dataobj).astype(int)
    return 2 * np.sum((A == l) & (T == l)) / max(1, np.sum(A == l) + np.sum(T == l))
for l in (3, 7):
    wrong, fused, single = dice("wrong-alone", l), dice("fused1", l), dice("single", l)
    print(f"sulcus {l}: Dice wrong atlas alone {wrong:.3f}, right atlas alone {single:.3f}, fused {fused:.3f}")
    assert wrong < 0.2 and fused >= 0.8 and fused >= single - 0.05, (l, wrong, single, fused)
others = [dice("fused1", l) for l in range(1, 17) if l not in (3, 7)]
assert np.mean(others) >= 0.85, others
C = np.asarray(nib.load(f"{w}/fused1/anat/sub-t1_desc-lutconfidence_probseg.nii.gz").dataobj)
A = np.asarray(nib.load(f"{w}/fused1/anat/sub-t1_desc-lut_dseg.nii.gz").dataobj).astype(int)
assert C.shape == A.shape and np.all((C > 0) == (A > 0)) and C.max() <= 1.0
# Two of three atlases vote against the third on sulci 3 and 7: confidence there is lower.
swap, rest = np.isin(A, (3, 7)), (A > 0) & ~np.isin(A, (3, 7))
print(f"mean voxel confidence: swapped sulci {C[swap].mean():.3f}, the others {C[rest].mean():.3f}")
assert C[swap].mean() < C[rest].mean() - 0.1
stats = list(csv.DictReader(open(f"{w}/fused1/anat/sub-t1_desc-lut_stats.tsv"), delimiter="\t"))
assert all(0 < float(r["mean_confidence"]) <= 1 for r in stats if r["mean_confidence"] != "n/a")
tj = json.load(open(f"{w}/fused1/transfer.json"))
assert len(tj["atlases"]) == 3 and tj["fusion"]["method"] == "locally weighted"
g = nib.load(f"{w}/fused1/anat/sub-t1_desc-lutconfidence_probseg.shape.gii").darrays[0].data
assert g.min() >= 0 and g.max() <= 1 and np.any(g == 1.0), (g.min(), g.max())
PYEOF
# Atlases of different label tables: one line, nothing written.
cp -r "$work/right2" "$work/otherlut"
sed -i 's/sulcus-5\t/groove-5\t/' "$work/otherlut/lut.tsv"
# Its manifest records the new table, as an atlas built with it would (else the changed file is
# refused first, as changed since the build).
"$PY" - "$work/otherlut" <<'PYEOF'
import json, os, sys, zlib
d = sys.argv[1]
m = json.load(open(os.path.join(d, "manifest.json")))
data = open(os.path.join(d, "lut.tsv"), "rb").read()
m["files"]["lut.tsv"] = {"bytes": len(data), "crc32": "%08x" % zlib.crc32(data)}
json.dump(m, open(os.path.join(d, "manifest.json"), "w"), indent=1)
PYEOF
if "$BM" transfer "$P" --atlas "$work/right1" --atlas "$work/otherlut" -o "$work/o1" --no-pictures 2>"$work/err"; then
  echo "different label tables: accepted"; exit 1
fi
[ "$(grep -c '^brainmatch: error:' "$work/err")" -eq 1 ] && grep '^brainmatch: error:' "$work/err" | grep -q "label table differs" \
  || { echo "different label tables: bad message"; cat "$work/err"; exit 1; }
[ ! -e "$work/o1/anat" ] || { echo "different label tables: wrote output"; exit 1; }
if "$BM" transfer "$P" --atlas-list "$work/nothing.txt" -o "$work/o2" 2>"$work/err"; then echo "missing list: accepted"; exit 1; fi
grep -q "nothing.txt" "$work/err" || { cat "$work/err"; exit 1; }
echo "fusion end to end: ok"
