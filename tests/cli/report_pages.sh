#!/usr/bin/env bash
# The QC report pages in headless Chromium (tools/web/check-report.js: no console errors, every
# image and link resolves, the viewer's canvases drawn, one label-table row per LUT label): a
# segment job's page after its folder was moved and rebuilt by `brainmatch report` (the same
# bytes as the run wrote), and a cohort of a phantom patient and a refused image (the
# complete subject's report, the failed subject's with its error at the top, group/index.html).
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
WEB=$3
if [ ! -x /usr/bin/chromium ] || [ ! -d "$WEB/node_modules/playwright-core" ]; then
  echo "report_pages: /usr/bin/chromium or $WEB/node_modules is missing; run scripts/setup"
  exit 1
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$BM" phantom -o "$work/a" --seed 5 --sulci 12 2>/dev/null
"$BM" phantom -o "$work/b" --seed 5 --sulci 12 --deform-mm 5 --noise 0.02 2>/dev/null
printf 'index\tname\tcolor\n' > "$work/lut.tsv"
for i in $(seq 1 12); do printf '%d\tsulcus-%d\t#%02x7040\n' "$i" "$i" $((i * 20)) >> "$work/lut.tsv"; done
"$BM" atlas build --t1 "$work/a/t1.nii.gz" --labels "$work/a/labels.nii.gz" --lut "$work/lut.tsv" -o "$work/atlas" 2>/dev/null

# A segment job's report; the folder moved, its report rebuilt: the same bytes.
"$BM" segment "$work/b/t1.nii.gz" -o "$work/seg" 2>/dev/null
mv "$work/seg" "$work/moved"
cp "$work/moved/qc/report.html" "$work/report-as-run.html"
cp "$work/moved/qc/report-data.js" "$work/data-as-run.js"
rm "$work/moved/qc/report.html" "$work/moved/qc/report-data.js" "$work/moved/qc/niivue.umd.js"
"$BM" report "$work/moved" 2>/dev/null
cmp "$work/moved/qc/report.html" "$work/report-as-run.html"
cmp "$work/moved/qc/report-data.js" "$work/data-as-run.js"

# A cohort: one phantom patient, one label map (refused: not a T1).
printf 'subject_id\tpath\n01\t%s\n02\t%s\n' "$work/b/t1.nii.gz" "$work/a/labels.nii.gz" > "$work/list.tsv"
if "$BM" cohort "$work/list.tsv" -o "$work/cohort" --atlas "$work/atlas" --jobs 1 --threads 2 2>/dev/null; then
  echo "report_pages: the cohort with a label map as a subject reported success"; exit 1
fi
"$PY" - "$work" <<'PYEOF'
import html, json, sys
w = sys.argv[1]
failed = open(f"{w}/cohort/sub-02/qc/report.html").read()
error = json.load(open(f"{w}/cohort/sub-02/brainmatch-status.json"))["error"]
warnings = failed[failed.index('id="warnings"'):failed.index("</section>")]
assert "This subject failed" in warnings and html.escape(error) in warnings, warnings
index = open(f"{w}/cohort/group/index.html").read()
assert index.count('<tr class="failed">') == 1 and "sub-01/qc/report.html" in index, "index rows"
print("report_pages: the failed subject's error is at the top of its report; the index lists both subjects")
PYEOF
node "$WEB/check-report.js" "$work/moved/qc/report.html" "$work/cohort/sub-01/qc/report.html" \
  "$work/cohort/sub-02/qc/report.html" "$work/cohort/group/index.html"
