#!/usr/bin/env bash
# End to end: `brainmatch compare` between two phantoms of the same anatomy (seed 4), the
# second deformed by up to 8 mm on an anisotropic oblique grid with noise: the tables are
# written, agree with the JSON, and the coarse graphs match (>= 90 % of the nodes, every
# matched pair on the same planted sulcus); a missing input is one clear error and leaves
# no output folder behind.
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$BM" phantom -o "$work/a" --seed 4 --sulci 14 2>/dev/null
"$BM" phantom -o "$work/b" --seed 4 --sulci 14 --deform-mm 8 --spacing 1.3,1.5,1.8 --oblique-deg 20 --noise 0.03 2>/dev/null
"$BM" compare "$work/b/t1.nii.gz" "$work/a/t1.nii.gz" -o "$work/cmp" 2>/dev/null
"$PY" - "$work" <<'PYEOF'
import csv, json, sys
import numpy as np
work = sys.argv[1]
rows = list(csv.DictReader(open(f"{work}/cmp/similarity.tsv"), delimiter="\t"))
j = json.load(open(f"{work}/cmp/similarity.json"))
assert len(rows) == len(j["levels"]) == 4, rows
for r, l in zip(rows, j["levels"]):
    assert int(r["matched"]) == l["matched"] and abs(float(r["edit_distance"]) - l["edit_distance"]) < 1e-4
coarse = rows[-1]
assert float(coarse["fraction_matched"]) >= 0.9, coarse
# Every coarse pair lies on the same planted sulcus: nearest planted centroid on each side.
def planted(side):
    return np.array([s["centroid"] for s in json.load(open(f"{work}/{side}/sulci.json"))["sulci"]])
pa, pb = planted("a"), planted("b")
m = list(csv.DictReader(open(f"{work}/cmp/match/level-3.tsv"), delimiter="\t"))
assert len(m) == int(coarse["matched"])
for r in m:  # A is the deformed phantom (b/), B the undeformed one (a/)
    ca = np.array([float(r[k]) for k in ("a_x", "a_y", "a_z")])
    cb = np.array([float(r[k]) for k in ("b_x", "b_y", "b_z")])
    sa = int(np.argmin(np.linalg.norm(pb - ca, axis=1)))
    sb = int(np.argmin(np.linalg.norm(pa - cb, axis=1)))
    assert sa == sb, (r, sa, sb)
print(f"compare: coarse {coarse['nodes_a']}/{coarse['nodes_b']} nodes, {coarse['matched']} matched, "
      f"edit distance {float(coarse['edit_distance']):.3f}")
PYEOF
# The same comparison from the two segment output folders (read back, not segmented again):
# the same matches and edit distances at every level.
"$BM" segment "$work/b/t1.nii.gz" -o "$work/seg-b" --no-pictures 2>/dev/null
"$BM" segment "$work/a/t1.nii.gz" -o "$work/seg-a" --no-pictures 2>/dev/null
"$BM" compare "$work/seg-b" "$work/seg-a" -o "$work/cmp-folders" 2>/dev/null
"$PY" - "$work" <<'PYEOF'
import csv, sys
work = sys.argv[1]
img = list(csv.DictReader(open(f"{work}/cmp/similarity.tsv"), delimiter="\t"))
fol = list(csv.DictReader(open(f"{work}/cmp-folders/similarity.tsv"), delimiter="\t"))
for x, y in zip(img, fol):
    assert x["matched"] == y["matched"] and x["edges_kept"] == y["edges_kept"], (x, y)
    assert abs(float(x["mean_residual_mm"]) - float(y["mean_residual_mm"])) < 0.05, (x, y)
for k in range(4):
    a = [r[:2] for r in csv.reader(open(f"{work}/cmp/match/level-{k}.tsv"), delimiter="\t")]
    b = [r[:2] for r in csv.reader(open(f"{work}/cmp-folders/match/level-{k}.tsv"), delimiter="\t")]
    assert a == b, k
print("compare on segment folders: same matches as on the images")
PYEOF
"$BM" segment "$work/a/t1.nii.gz" -o "$work/seg-a3" --no-pictures --levels 100,40,10 2>/dev/null
if "$BM" compare "$work/seg-b" "$work/seg-a3" -o "$work/bad-levels" 2>"$work/err"; then
  echo "compare accepted folders with different levels"; exit 1
fi
grep -q "3 levels, but .*seg-b has 4; segment both with the same --levels" "$work/err" || { cat "$work/err"; exit 1; }
# Bad input: a missing second image.
if "$BM" compare "$work/b/t1.nii.gz" "$work/missing.nii.gz" -o "$work/bad" 2>"$work/err"; then
  echo "compare accepted a missing image"; exit 1
fi
grep -q "missing.nii.gz" "$work/err" || { cat "$work/err"; exit 1; }
[ "$(wc -l < "$work/err")" -eq 1 ] || { cat "$work/err"; exit 1; }
[ ! -e "$work/bad/similarity.tsv" ] || { echo "half-written output"; exit 1; }
echo "compare end to end: ok"
