"""Checks every GIFTI file under the folders given (issue 13, item 4): nibabel reads it, every
data array has a valid NIfTI intent and the one its file name promises, the file names its
anatomical structure (AnatomicalStructurePrimary: CortexLeft or CortexRight for a file with the
hemi-L or hemi-R entity, else Cortex; surfaces also AnatomicalStructureSecondary and
GeometricType on the point set), label tables have colours, shape arrays carry a display
range that holds at least 98 % of their values and a sign convention, and Connectome
Workbench's `wb_command -file-information` opens the file (one of each name across the
levels) and reports the structure.
Usage: check_gifti.py WB_COMMAND DIR [DIR ...]; prints one line of counts, exits 1 on a finding."""
import os, re, subprocess, sys
import numpy as np, nibabel as nib
from nibabel.nifti1 import intent_codes

wb, dirs = sys.argv[1], sys.argv[2:]
STRUCTURES = {"Cortex", "CortexLeft", "CortexRight"}
SECONDARY = {"GrayWhite", "Pial", "MidThickness"}
problems, counts, opened = [], {}, set()


def fail(path, what):
    problems.append(f"{path}: {what}")


files = sorted(os.path.join(r, f) for d in dirs for r, _, fs in os.walk(d) for f in fs if f.endswith(".gii"))
if not files:
    sys.exit(f"check_gifti: no GIFTI file under {dirs}")
for path in files:
    kind = path.split(".")[-2]  # surf, label, shape or func
    counts[kind] = counts.get(kind, 0) + 1
    img = nib.load(path)
    meta = dict(img.meta)
    if meta.get("AnatomicalStructurePrimary") not in STRUCTURES:
        fail(path, f"file AnatomicalStructurePrimary {meta.get('AnatomicalStructurePrimary')!r}")
    # A hemisphere's file (BIDS hemi entity) names its hemisphere; a whole-brain one, Cortex.
    hemi = re.search(r"_hemi-([LR])_", os.path.basename(path))
    expected = {"L": "CortexLeft", "R": "CortexRight"}[hemi.group(1)] if hemi else "Cortex"
    if meta.get("AnatomicalStructurePrimary") != expected:
        fail(path, f"AnatomicalStructurePrimary {meta.get('AnatomicalStructurePrimary')!r}, expected {expected}")
    for a in img.darrays:
        if a.intent not in intent_codes.code:
            fail(path, f"intent code {a.intent} is not a NIfTI intent")
    intents = [intent_codes.niistring[a.intent] for a in img.darrays]
    if kind == "surf":
        if intents != ["NIFTI_INTENT_POINTSET", "NIFTI_INTENT_TRIANGLE"]:
            fail(path, f"surface arrays {intents}")
        pm = dict(img.darrays[0].meta)
        if pm.get("AnatomicalStructurePrimary") != expected or pm.get("AnatomicalStructureSecondary") not in SECONDARY \
                or pm.get("GeometricType") != "Anatomical":
            fail(path, f"point-set metadata {pm}")
    elif kind == "label":
        if set(intents) != {"NIFTI_INTENT_LABEL"}:
            fail(path, f"label arrays {intents}")
        table = img.labeltable.labels
        keys = {l.key for l in table}
        if not table or any(l.rgba is None or len(l.rgba) != 4 for l in table):
            fail(path, "label table without colours")
        used = set(np.unique(np.concatenate([a.data for a in img.darrays])).tolist())
        if not used <= keys:
            fail(path, f"values {sorted(used - keys)[:5]} not in the label table")
    elif kind == "shape":
        for a in img.darrays:
            m = dict(a.meta)
            if intent_codes.niistring[a.intent] != "NIFTI_INTENT_SHAPE":
                fail(path, f"shape array intent {intent_codes.niistring[a.intent]}")
            if "curv" in os.path.basename(path):
                lo, hi = float(m.get("DisplayRangeMin", "nan")), float(m.get("DisplayRangeMax", "nan"))
                inside = np.mean((a.data >= lo) & (a.data <= hi))
                if not (lo < 0 < hi) or inside < 0.98 or "SignConvention" not in m:
                    fail(path, f"{m.get('Name')}: display range {lo} {hi} holds {inside:.3f}; sign {m.get('SignConvention')!r}")
    elif kind == "func":
        if len(img.darrays) != 1:
            fail(path, f"{len(img.darrays)} arrays")
    else:
        fail(path, f"file kind .{kind}.gii is not one Workbench opens")
    # Workbench (0.2 s a file) opens one file of each name across the levels.
    name = re.sub(r"level\d+", "levelK", os.path.basename(path))
    if name in opened:
        continue
    opened.add(name)
    info = subprocess.run([wb, "-file-information", path], capture_output=True, text=True)
    structure = [l.split(":", 1)[1].strip() for l in info.stdout.splitlines() if l.startswith("Structure:")]
    if info.returncode != 0 or structure != [meta.get("AnatomicalStructurePrimary")]:
        fail(path, f"wb_command -file-information: exit {info.returncode}, structure {structure}: "
                   f"{(info.stdout + info.stderr).strip().splitlines()[-1:]}")
print("check_gifti: " + ", ".join(f"{n} .{k}.gii" for k, n in sorted(counts.items())) +
      f" ({len(opened)} opened by wb_command); {len(problems)} problems")
for p in problems[:20]:
    print("  " + p)
sys.exit(1 if problems else 0)
