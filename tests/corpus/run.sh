#!/usr/bin/env bash
# The hostile-input corpus (docs/reliability.md): makes the cases in a temporary folder
# (make_corpus.py: a tiny phantom, its atlas, then every bad file) and runs them
# (run_corpus.py: one PASS/FAIL line each, a summary, exit 1 when any case fails).
#
# Usage: run.sh BRAINMATCH [PYTHON3] [NAME_REGEX]
#   BRAINMATCH_CORPUS_VMEM_MB   virtual-memory bound per case (default 4096; 0: none, for ASan)
#   BRAINMATCH_CORPUS_TIMEOUT   seconds before a case counts as hung (default 60)
#   BRAINMATCH_CORPUS_KEEP      a folder to make the corpus in and keep (default: a temporary one)
set -u
if [[ $# -lt 1 ]]; then
  echo "usage: $0 BRAINMATCH [PYTHON3] [NAME_REGEX]" >&2
  exit 2
fi
BM=$(realpath "$1")
PY=${2:-/usr/bin/python3}
HERE=$(cd "$(dirname "$0")" && pwd)
# A sanitizer build (ASan, TSan: GCC's links libasan, clang's is static) reserves terabytes of
# address space: no virtual-memory bound then.
# Its commands also run 3-10 times slower: the refusal-time bounds (`quick`) are scaled by 4
# (nb_t2_like, refused after the segmentation, took 20.1 s of its 20 under ASan + UBSan) and
# the per-case timeout is 240 s.
if grep -qa -e __asan_init -e __tsan_init "$BM"; then
  [[ -n ${BRAINMATCH_CORPUS_VMEM_MB:-} ]] || export BRAINMATCH_CORPUS_VMEM_MB=0
  [[ -n ${BRAINMATCH_CORPUS_SLOWDOWN:-} ]] || export BRAINMATCH_CORPUS_SLOWDOWN=4
  [[ -n ${BRAINMATCH_CORPUS_TIMEOUT:-} ]] || export BRAINMATCH_CORPUS_TIMEOUT=240
fi
if [[ -n ${BRAINMATCH_CORPUS_KEEP:-} ]]; then
  WORK=$BRAINMATCH_CORPUS_KEEP
  mkdir -p "$WORK"
else
  WORK=$(mktemp -d "${TMPDIR:-/tmp}/brainmatch_corpus.XXXXXX")
  trap 'chmod -R u+rwX "$WORK" 2>/dev/null; rm -rf "$WORK"' EXIT
fi
"$PY" "$HERE/make_corpus.py" "$WORK" "$BM" || { echo "FAIL: could not make the corpus"; exit 1; }
"$PY" "$HERE/run_corpus.py" "$WORK" "$BM" ${3:+"$3"}
