#!/usr/bin/env bash
# The front end on known answers made from Debian's Colin27 (scripts/make-colin-variant):
# the head moved by a known smooth map onto an oblique, anisotropic grid with Rician noise
# and a +-20 % bias field, and its skull-stripped twin (same map, noise and field).
#  - brainmask: `auto` says head / stripped; the head's mask against the moved ch2bet mask:
#    Dice >= 0.95, >= 99 % of the brain kept; the twin's mask likewise.
#  - transfer (default atlas) on both: >= 97 % of the labelled voxels inside the true brain
#    (the moved ch2bet mask) or labelled by the moved AAL truth (AAL labels the CSF around the
#    brain too, and its labels reach 3 mm beyond the brain through the map), >= 99 % within 5 mm
#    of the brain, at most 0.1 % beyond 8 mm (on the skull and scalp); agreement with the moved
#    AAL truth where both label within 0.03 of the twin's.
#  - a clean stripped twin (no noise, no field): the noisy, biased twin's agreement with the AAL
#    truth lies within 0.02 of the clean one's.
#  - refusals: a label map, a binary mask, noise and a T2-like image given as the T1 get one
#    line naming the file, exit 2 and no output folder; so does a brain whose header turns it
#    by 90 degrees (the global alignment fails; after the segmentation's progress lines);
#    --force goes on and marks run.json.
# Usage: front_end.sh BRAINMATCH PYTHON3 SCRIPTS_DIR
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
SCRIPTS=$3
T=/usr/share/mricron/templates
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

for kind in head brain clean; do
  flag="--noise 0.04 --bias 0.2"
  [[ $kind == brain ]] && flag="$flag --brain"
  [[ $kind == clean ]] && flag="--noise 0 --bias 0 --brain"
  "$SCRIPTS/make-colin-variant" "$work/$kind" --seed 2 --spacing 1.5,1.4,1.6 --oblique-deg 25 \
    --deform-mm 3 $flag >/dev/null
  "$BM" brainmask "$work/$kind/t1.nii.gz" -o "$work/mask-$kind" 2>"$work/mask-$kind.log"
  "$BM" transfer "$work/$kind/t1.nii.gz" -o "$work/tr-$kind" --no-pictures 2>"$work/tr-$kind.log"
done

"$PY" - "$work" <<'PYEOF'
import glob, sys, json, numpy as np, nibabel as nib
from scipy import ndimage
w = sys.argv[1]
def load(p): return np.asarray(nib.load(p).dataobj)
truth = load(f"{w}/head/brainmask.nii.gz") > 0
dist = ndimage.distance_transform_edt(~truth, sampling=nib.load(f"{w}/head/brainmask.nii.gz").header.get_zooms())
near, near8 = dist <= 5.0, dist <= 8.0
aal = load(f"{w}/head/truth.nii.gz")
agree = {}
for kind, decision in (("head", "head"), ("brain", "stripped"), ("clean", "stripped")):
    run = json.load(open(f"{w}/mask-{kind}/run.json"))["brain_mask"]
    assert run["decision"] == decision, (kind, run["decision"], run["evidence"]["reason"])
    m = load(glob.glob(f"{w}/mask-{kind}/anat/*_desc-brain_mask.nii.gz")[0]) > 0
    dice = 2 * (m & truth).sum() / (m.sum() + truth.sum())
    kept = (m & truth).sum() / truth.sum()
    print(f"{kind}: {decision}, mask Dice {dice:.4f}, kept {100 * kept:.2f} %, "
          f"bias applied {run['bias_correction']['applied']}")
    assert dice >= 0.95 and kept >= 0.99, (kind, dice, kept)
    lab = load(glob.glob(f"{w}/tr-{kind}/anat/*_desc-AAL_dseg.nii.gz")[0])
    inside = ((truth | (aal > 0)) & (lab > 0)).sum() / (lab > 0).sum()
    within = (near & (lab > 0)).sum() / (lab > 0).sum()
    far = (~near8 & (lab > 0)).sum() / (lab > 0).sum()
    both = (lab > 0) & (aal > 0)
    agree[kind] = (lab[both] == aal[both]).mean()
    print(f"{kind}: transfer labels inside the brain or AAL's extent {100 * inside:.2f} % (inside the brain "
          f"{100 * (truth & (lab > 0)).sum() / (lab > 0).sum():.2f} %), within 5 mm {100 * within:.2f} %, "
          f"beyond 8 mm {100 * far:.3f} %, agreement with AAL {agree[kind]:.4f}")
    assert inside >= 0.97 and within >= 0.99 and far <= 0.001, (kind, inside, within, far)
    tj = json.load(open(f"{w}/tr-{kind}/run.json"))
    assert tj["brain_mask"]["decision"] == decision and tj["warnings"] == [], tj["warnings"]
assert agree["head"] >= agree["brain"] - 0.03, agree
assert abs(agree["brain"] - agree["clean"]) <= 0.02, agree
# Images that are not T1 brains.
t1 = nib.load("/usr/share/mricron/templates/ch2bet.nii.gz")
b = np.asarray(t1.dataobj).astype(np.float32)
m = b > 0
nib.save(nib.Nifti1Image(np.where(m, b.max() - b + 10, 0).astype(np.float32), t1.affine), f"{w}/t2like.nii.gz")
nib.save(nib.Nifti1Image(m.astype(np.uint8), t1.affine), f"{w}/binary.nii.gz")
rng = np.random.default_rng(3)
nib.save(nib.Nifti1Image(rng.uniform(0, 100, b.shape).astype(np.float32), t1.affine), f"{w}/noise.nii.gz")
# A brain whose header turns it by 90 degrees about the left-right axis (a wrong orientation).
turn = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)
nib.save(nib.Nifti1Image(b, turn @ t1.affine), f"{w}/turned.nii.gz")
PYEOF

check_refused() {  # FILE PATTERN [--after-progress]
  local out="$work/refused-$(basename "$1" .nii.gz)"
  set +e
  "$BM" transfer "$1" -o "$out" --no-pictures 2>"$out.err"
  local rc=$?
  set -e
  [[ $rc -eq 2 ]] || { echo "FAIL: $1: exit $rc, expected 2"; cat "$out.err"; exit 1; }
  if [[ ${3:-} == --after-progress ]]; then  # refused after the segmentation: its stage lines, then one error line
    [[ $(grep -c "error" "$out.err") -eq 1 ]] || { echo "FAIL: $1: not one error line"; cat "$out.err"; exit 1; }
    tail -1 "$out.err" >"$out.last" && mv "$out.last" "$out.err"
  fi
  [[ $(wc -l <"$out.err") -eq 1 ]] || { echo "FAIL: $1: not one line"; cat "$out.err"; exit 1; }
  grep -q "^brainmatch: error: $1: .*$2" "$out.err" || { echo "FAIL: $1: message"; cat "$out.err"; exit 1; }
  [[ ! -e $out ]] || { echo "FAIL: $1: $out was written"; exit 1; }
  echo "refused $(basename "$1"): $(cut -c1-140 "$out.err")"
}
check_refused "$T/aal.nii.gz" "label map"
check_refused "$work/binary.nii.gz" "label map or a mask"
check_refused "$work/noise.nii.gz" "outside the adult range"
check_refused "$work/t2like.nii.gz" "T2-weighted"
check_refused "$work/turned.nii.gz" "global alignment onto the atlas failed" --after-progress
"$BM" transfer "$work/turned.nii.gz" -o "$work/turned-forced" --no-pictures --force 2>/dev/null
"$PY" -c "import json,sys; w=json.load(open(sys.argv[1]))['warnings']; assert len(w)==1 and 'global alignment' in w[0], w" "$work/turned-forced/run.json"
# --force goes on and marks the run.
"$BM" surface "$work/t2like.nii.gz" -o "$work/forced" --levels 100,50 2>/dev/null
"$PY" -c "import json,sys; w=json.load(open(sys.argv[1]))['warnings']; assert len(w)==1 and 'T2' in w[0], w" "$work/forced/run.json"
echo "front end: all checks passed"
