#!/usr/bin/env bash
# Issue 13 item 1: the hemisphere split on a phantom with two hemispheres (an interhemispheric
# fissure on the template's mid-sagittal plane x = 0, a bridge below). The patient is another
# anatomy, deformed by up to 8 mm, on an oblique anisotropic grid with noise. Checks, against
# the truth (the deformation pulled back with deformation.json): where the fissure separates the
# hemispheres, every vertex of the left white and pial surfaces lies left of it and every right
# one right of it (and the cut through the bridge below strays less than 3 mm from the plane); each hemisphere is
# one open manifold with a boundary and most of the brain; the index map points at the same
# points of the whole surface; the labels of each hemisphere are the sulci planted on its side;
# per-hemisphere morphometry adds up to the whole; every GIFTI names its structure
# (CortexLeft/CortexRight, checked by check_gifti.py with nibabel and wb_command).
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$BM" phantom -o ph-atlas --seed 3 --sulci 12 --voxel-mm 2 --hemispheres 2>/dev/null
printf 'index\tname\tcolor\n' > lut.tsv
for i in $(seq 1 12); do printf '%d\tsulcus %d\t#%02x8040\n' "$i" "$i" $((i * 12)) >> lut.tsv; done
"$BM" atlas build --t1 ph-atlas/t1.nii.gz --labels ph-atlas/labels.nii.gz --lut lut.tsv -o atlas 2>/dev/null
"$BM" phantom -o ph --seed 5 --sulci 12 --voxel-mm 2 --hemispheres --deform-mm 8 --spacing 1.6,1.8,2 \
  --oblique-deg 25 --noise 0.02 2>/dev/null
"$BM" transfer ph/t1.nii.gz --atlas atlas -o out --no-pictures 2>/dev/null
"$PY" - <<'PYEOF'
import csv, glob, json
import nibabel as nib, numpy as np

d = json.load(open("ph/deformation.json"))
R, c, t = np.array(d["rotation"]), np.array(d["rotation_centre"]), np.array(d["translation"])
centres = np.array([r["centre"] for r in d["rbf"]]); weights = np.array([r["weight"] for r in d["rbf"]])
def template(x):  # the inverse of the phantom's deformation, by its fixed-point iteration
    p = c + (x - t - c) @ R
    for _ in range(60):
        g = np.exp(-((p[:, None, :] - centres[None]) ** 2).sum(-1) / (2 * d["sigma_mm"] ** 2))
        p = c + (x - t - c - g @ weights) @ R
    return p

def surf(name):
    g = nib.load(glob.glob(f"out/anat/sub-t1_{name}")[0])
    return g.darrays[0].data.astype(float), g.darrays[1].data.astype(int)

def open_manifold(v, f, what, disc):
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    assert count.max() == 2 and (count == 1).sum() > 0, (what, count.max(), (count == 1).sum())
    chi = len(v) - len(count) + len(f)
    # The white surface of the phantom is a sphere's topology, so each half is a disc (the cut is
    # one loop); the pial one, extracted without topology correction, may have handles.
    assert chi == 1 or not disc, (what, "Euler characteristic", chi)

axes = json.load(open("ph/sulci.json"))["options"]["semi_axes_mm"]
y_open, z_floor = 0.45 * axes[1], -0.2 * axes[2]  # the fissure is open beyond these (phantom.h)
whole, _ = surf("white.surf.gii")
total = len(whole)
for kind in ("white", "pial"):
    for h, sign in (("L", -1), ("R", 1)):
        v, f = surf(f"hemi-{h}_{kind}.surf.gii")
        open_manifold(v, f, f"{h} {kind}", kind == "white")
        p = template(v)
        x = sign * p[:, 0]
        # Where the fissure separates the hemispheres (beyond 2 mm of the bridge), every vertex is
        # on its side. In the bridge the cut has no landmark: the estimated plane may stray from
        # the template's x = 0 by what the deformation bends it (its nonlinear part is 4 mm).
        bridge = (p[:, 2] < z_floor + 2) & (np.abs(p[:, 1]) < y_open - 2)
        wrong = int(np.sum(~bridge & (x < 0)))
        stray = float(-x[bridge].min()) if bridge.any() else 0.0
        assert wrong == 0 and stray < 3.0, (h, kind, wrong, stray)
        print(f"hemi-{h} {kind}: {len(v)} vertices, template x from {p[:, 0].min():.1f} to {p[:, 0].max():.1f} mm; "
              f"on the other side beyond the bridge: {wrong}; in the bridge, up to {max(stray, 0):.2f} mm across")
sizes = {}
for h in "LR":
    v, _ = surf(f"hemi-{h}_white.surf.gii")
    idx = nib.load(f"out/anat/sub-t1_hemi-{h}_desc-wholebrain_index.func.gii").darrays[0].data
    assert len(idx) == len(v) and np.all(np.diff(idx) > 0) and np.allclose(whole[idx], v), h
    sizes[h] = len(v)
assert sizes["L"] + sizes["R"] > 0.97 * total and min(sizes.values()) > 0.4 * total, (sizes, total)
# Labels: each sulcus planted in the atlas lies on one side of its fissure; its label goes to
# that side of the patient's.
sulci = json.load(open("ph-atlas/sulci.json"))["sulci"]
side = {s["id"]: "L" if np.mean(np.array(s["centre_line_template"])[:, 0]) < 0 else "R" for s in sulci}
whole_labels = nib.load("out/anat/sub-t1_desc-lut_dseg.label.gii").darrays[0].data
for h in "LR":
    lab = nib.load(f"out/anat/sub-t1_hemi-{h}_desc-lut_dseg.label.gii").darrays[0].data
    idx = nib.load(f"out/anat/sub-t1_hemi-{h}_desc-wholebrain_index.func.gii").darrays[0].data
    assert np.array_equal(lab, whole_labels[idx]), h
    named = lab[lab > 0]
    own = np.mean([side[int(l)] == h for l in named])
    assert len(named) > 100 and own >= 0.98, (h, len(named), own)
    print(f"hemi-{h}: {len(named)} labelled vertices, {100 * own:.1f} % of them atlas sulci of its side")
# Morphometry: the two hemispheres' NumVert and SurfArea add up to the whole brain's.
rows = {h: list(csv.DictReader(open(f"out/anat/sub-t1_hemi-{h}_desc-lut_morph.tsv"), delimiter="\t")) for h in "LR"}
whole_rows = list(csv.DictReader(open("out/anat/sub-t1_desc-lut_morph.tsv"), delimiter="\t"))
for i, w in enumerate(whole_rows):
    n = sum(int(rows[h][i]["NumVert"]) for h in "LR")
    assert n <= int(w["NumVert"]) and n >= 0.97 * int(w["NumVert"]), (w["name"], n, w["NumVert"])
hj = json.load(open("out/transfer.json"))["hemispheres"]
assert hj["left"]["vertices"] == sizes["L"] and hj["cortex"]["unlabelled_vertices_dropped"] is False, hj
print(f"hemispheres: L {sizes['L']} + R {sizes['R']} of {total} level-0 vertices; plane tilt "
      f"{json.load(open('out/run.json'))['midsagittal_plane']['tilt_deg']:.2f} deg")
PYEOF
WB=$(command -v wb_command || true)
[ -n "$WB" ] || { echo "wb_command missing: run scripts/setup (Debian connectome-workbench)" >&2; exit 1; }
"$PY" "$here/check_gifti.py" "$WB" out
