#!/usr/bin/env bash
# End to end: `brainmatch atlas build` on a phantom with its planted-sulcus labels, then
# `brainmatch transfer` onto the same anatomy deformed by up to 8 mm on an anisotropic
# oblique grid with noise. Checks the outputs (grid and header of the dseg.nii.gz equal to the
# patient's, LUT, stats, GIFTI labels; every GIFTI's structure and intent, with nibabel and
# Connectome Workbench's wb_command), the Dice of the transferred labels, identical bytes
# on a rerun, and the bad-input cases: atlas without manifest, atlas of another format
# version, label map on another grid, a patient that is not a brain, a 2-D patient.
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$BM" phantom -o "$work/a" --seed 3 --sulci 16 2>/dev/null
"$BM" phantom -o "$work/b" --seed 3 --sulci 16 --deform-mm 8 --spacing 1.3,1.5,1.8 --oblique-deg 20 --noise 0.03 2>/dev/null
printf 'index\tname\tcolor\n' > "$work/lut.tsv"
for i in $(seq 1 16); do printf '%d\tsulcus-%d\t#%02x8040\n' "$i" "$i" $((i * 12)) >> "$work/lut.tsv"; done
"$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/a/labels.nii.gz" --lut "$work/lut.tsv" -o "$work/atlas" 2>/dev/null
"$BM" transfer "$work/b/t1.nii.gz" --atlas "$work/atlas" -o "$work/out" --no-pictures 2>/dev/null
"$PY" - "$work" <<'PYEOF'
import csv, json, sys
import nibabel as nib, numpy as np
w = sys.argv[1]
d = nib.load(f"{w}/out/anat/sub-t1_desc-lut_dseg.nii.gz"); t = nib.load(f"{w}/b/labels.nii.gz"); p = nib.load(f"{w}/b/t1.nii.gz")
assert d.shape == p.shape and np.allclose(d.affine, p.affine, atol=1e-4), (d.affine, p.affine)
assert d.get_data_dtype().kind == "i"
A = np.asarray(d.dataobj).astype(int); T = np.asarray(t.dataobj).astype(int)
dice = [2 * np.sum((A == l) & (T == l)) / (np.sum(A == l) + np.sum(T == l)) for l in range(1, 17)]
assert np.mean(dice) >= 0.85, dice
lut = list(csv.DictReader(open(f"{w}/out/anat/sub-t1_desc-lut_dseg.tsv"), delimiter="\t"))
assert [int(r["index"]) for r in lut] == list(range(1, 17)) and lut[0]["color"] == "#0c8040", lut[0]
stats = list(csv.DictReader(open(f"{w}/out/anat/sub-t1_desc-lut_stats.tsv"), delimiter="\t"))
assert len(stats) == 16 and all(float(r["volume_mm3"]) > 0 for r in stats)
morph = list(csv.DictReader(open(f"{w}/out/anat/sub-t1_desc-lut_morph.tsv"), delimiter="\t"))
assert [r["name"] for r in morph] == [r["name"] for r in stats], morph[:2]
for m, s in zip(morph, stats):  # the same vertices and areas as stats.tsv; the phantom's ribbon is 3 mm
    assert abs(float(m["SurfArea_mm2"]) - float(s["surface_area_mm2"])) < 0.01 + 1e-4 * float(s["surface_area_mm2"]), (m, s)
    if int(m["NumVert"]) > 0:
        assert 2.0 < float(m["ThickAvg_mm"]) <= 5.0 and float(m["GrayVol_mm3"]) > 0, m
        assert float(m["SulcalDepthMax_mm"]) >= float(m["SulcalDepthMean_mm"]) >= 0, m
sulci = list(csv.DictReader(open(f"{w}/out/anat/sub-t1_desc-sulci_morph.tsv"), delimiter="\t"))
graph0 = json.load(open(f"{w}/out/graph/level-0.json"))
assert len(sulci) == len(graph0["nodes"]) > 0, (len(sulci), len(graph0["nodes"]))
named = [s for s in sulci if s["atlas_index"] != "0"]
assert len(named) >= 0.8 * len(sulci) and all(0 < float(s["atlas_share"]) <= 1 for s in named), sulci[:3]
assert all(float(s["area_mm2"]) > 0 and float(s["depth_mm"]) >= 0 for s in sulci)
g = nib.load(f"{w}/out/anat/sub-t1_desc-lut_dseg.label.gii")
assert set(np.unique(g.darrays[0].data)) <= set(range(0, 17)) and len(g.labeltable.labels) == 17
m = json.load(open(f"{w}/atlas/manifest.json"))
assert m["format_version"] == 2 and m["label_set"] == "lut" and len(m["inputs"]["t1"]["crc32"]) == 8
tj = json.load(open(f"{w}/out/transfer.json"))
assert tj["levels"][-1]["matched"] >= 15, tj["levels"]
print(f"transfer: Dice mean {np.mean(dice):.3f} min {np.min(dice):.3f}; coarse matched {tj['levels'][-1]['matched']}")
PYEOF
# Every GIFTI of the transfer and of the atlas: structure, intents, label colours, curvature
# display ranges, and Connectome Workbench opens them (issue 13).
WB=$(command -v wb_command || true)
[ -n "$WB" ] || { echo "wb_command missing: run scripts/setup (Debian connectome-workbench)" >&2; exit 1; }
"$PY" "$(dirname "$0")/check_gifti.py" "$WB" "$work/out" "$work/atlas"
# Same inputs, same bytes, with one thread and with two (the report viewer's T1 too: with
# --no-pictures the run makes it as well, on a thread of its own beside N4 with two threads).
"$BM" transfer "$work/b/t1.nii.gz" --atlas "$work/atlas" -o "$work/out1" --no-pictures --threads 1 2>/dev/null
"$BM" transfer "$work/b/t1.nii.gz" --atlas "$work/atlas" -o "$work/out2" --no-pictures --threads 2 2>/dev/null
for f in anat/sub-t1_desc-lut_dseg.nii.gz anat/sub-t1_desc-lut_dseg.label.gii match/level-3.tsv anat/sub-t1_desc-lut_stats.tsv \
    anat/sub-t1_white.surf.gii graph/level-3.json qc/report-t1.js; do
  cmp "$work/out1/$f" "$work/out2/$f"
  cmp "$work/out/$f" "$work/out2/$f"
done

expect_error() {  # expect_error NAME PATTERN OUTDIR -- command...
  local name=$1 pattern=$2 out=$3
  shift 4
  if "$@" 2>"$work/err"; then echo "$name: accepted"; exit 1; fi
  # Progress lines may precede it; the error itself is one line.
  [ "$(grep -c '^brainmatch: error:' "$work/err")" -eq 1 ] || { echo "$name: not one error line:"; cat "$work/err"; exit 1; }
  grep '^brainmatch: error:' "$work/err" | grep -q -- "$pattern" || { echo "$name: message lacks '$pattern':"; cat "$work/err"; exit 1; }
  [ ! -e "$out/anat" ] && [ ! -e "$out/manifest.json" ] || { echo "$name: wrote output"; exit 1; }
}
cp -r "$work/atlas" "$work/atlas-nomanifest"; rm "$work/atlas-nomanifest/manifest.json"
expect_error "no manifest" "manifest.json" "$work/o1" -- "$BM" transfer "$work/b/t1.nii.gz" --atlas "$work/atlas-nomanifest" -o "$work/o1"
cp -r "$work/atlas" "$work/atlas-v99"; sed -i 's/"format_version": 2/"format_version": 99/' "$work/atlas-v99/manifest.json"
expect_error "format version" "format version 99" "$work/o2" -- "$BM" transfer "$work/b/t1.nii.gz" --atlas "$work/atlas-v99" -o "$work/o2"
# Manifests with a field missing or of the wrong type (once a crash and raw library errors).
for case in nolevels:levels:"is missing" strlevels:levels:"is not an integer" zerolevels:levels:"is not an integer in" strformat:format:"not a brainmatch atlas manifest"; do
  IFS=: read -r name key pattern <<<"$case"
  cp -r "$work/atlas" "$work/atlas-$name"
  "$PY" - "$work/atlas-$name/manifest.json" "$name" <<'PYEOF'
import json, sys
p, name = sys.argv[1], sys.argv[2]
m = json.load(open(p))
if name == "nolevels": del m["levels"]
if name == "strlevels": m["levels"] = "four"
if name == "zerolevels": m["levels"] = 0
if name == "strformat": m["format"] = 7
json.dump(m, open(p, "w"))
PYEOF
  expect_error "manifest $name" "$pattern" "$work/o-$name" -- "$BM" transfer "$work/b/t1.nii.gz" --atlas "$work/atlas-$name" -o "$work/o-$name"
done
expect_error "label grid" "grid" "$work/o3" -- "$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/b/labels.nii.gz" --lut "$work/lut.tsv" -o "$work/o3"
expect_error "volume label not in the LUT" "volume label 999" "$work/o6" -- "$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/a/labels.nii.gz" --lut "$work/lut.tsv" --volume-labels 2,999 -o "$work/o6"
expect_error "bad volume label list" "--volume-labels" "$work/o7" -- "$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/a/labels.nii.gz" --lut "$work/lut.tsv" --volume-labels 5-x -o "$work/o7"
"$PY" - "$work" <<'PYEOF'
import sys, numpy as np, nibabel as nib
w = sys.argv[1]
g = np.stack(np.meshgrid(*[np.arange(96)] * 3, indexing="ij"), -1) - 47.5
ball = (np.linalg.norm(g, axis=-1) < 40).astype(np.float32) * 100
nib.save(nib.Nifti1Image(ball, np.diag([1.5, 1.5, 1.5, 1])), f"{w}/sphere.nii.gz")
from scipy import ndimage
rng = np.random.default_rng(2)
smooth = ndimage.gaussian_filter(ball, 2.0) + rng.normal(0, 2, ball.shape).astype(np.float32)
nib.save(nib.Nifti1Image(np.abs(smooth).astype(np.float32), np.diag([1.5, 1.5, 1.5, 1])), f"{w}/blob.nii.gz")
nib.save(nib.Nifti1Image(np.random.default_rng(1).random((64, 64)).astype(np.float32), np.eye(4)), f"{w}/flat.nii.gz")
PYEOF
expect_error "sphere" "a label map or a mask" "$work/o4" -- "$BM" transfer "$work/sphere.nii.gz" --atlas "$work/atlas" -o "$work/o4" --no-pictures
expect_error "blob" "does not look like a brain" "$work/o4b" -- "$BM" transfer "$work/blob.nii.gz" --atlas "$work/atlas" -o "$work/o4b" --no-pictures
expect_error "2-D" "flat.nii.gz" "$work/o5" -- "$BM" transfer "$work/flat.nii.gz" --atlas "$work/atlas" -o "$work/o5"
echo "transfer end to end: ok"
