#!/usr/bin/env bash
# `brainmatch segment` on a phantom with --threads 1, 2 and 4 (1 runs the plain path, 2 and 4
# the overlapped one with the background JobQueue and the multi-threaded writer): the same files,
# every one the same bytes (pictures included), run.json the same apart from its timings, peak
# memory and command line (qc/report.html, which shows those, is left out).
set -euo pipefail
BM=$1
PY=${2:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$BM" phantom -o "$work/p" --seed 11 --sulci 8 --voxel-mm 2 2>/dev/null
for t in 1 2 4; do
  # N4 runs on one ITK thread whatever --threads says; skipping it keeps the test short.
  "$BM" segment "$work/p/t1.nii.gz" -o "$work/t$t" --threads "$t" --no-bias-correction 2>/dev/null
done
(cd "$work/t1" && find . -type f | sort) > "$work/files1"
[ "$(wc -l < "$work/files1")" -ge 20 ] || { echo "too few outputs:"; cat "$work/files1"; exit 1; }
grep -q '\.png$' "$work/files1" || { echo "no pictures"; exit 1; }
for t in 2 4; do
  (cd "$work/t$t" && find . -type f | sort) > "$work/files$t"
  diff "$work/files1" "$work/files$t" || { echo "threads $t: other files"; exit 1; }
  while read -r f; do
    [ "$f" = ./run.json ] && continue
    [ "$f" = ./qc/report.html ] && continue  # shows run.json's timings, command line and peak memory
    cmp "$work/t1/$f" "$work/t$t/$f" || { echo "threads $t: $f differs"; exit 1; }
  done < "$work/files1"
done
"$PY" - "$work" <<'PYEOF'
import json, sys
w = sys.argv[1]
def strip(x):
    # Timings, memory and the command line (its -o and --threads) legitimately differ.
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items()
                if k not in ("timings_seconds", "peak_rss_bytes", "command")}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x
runs = [json.load(open(f"{w}/t{t}/run.json")) for t in (1, 2, 4)]
assert all("timings_seconds" in r for r in runs), runs[0].keys()
for t, r in zip((2, 4), runs[1:]):
    assert strip(r) == strip(runs[0]), f"threads {t}: run.json differs beyond timings"
print("segment threads 1/2/4: same bytes")
PYEOF
