# Sourced by the command-line tests. expect_error NAME PATTERN OUT -- command...: the command
# must exit 2 with exactly one stderr line, `brainmatch: error: ` and a message matching
# PATTERN, and leave no OUT. Writes the command's stderr to ./err (run from a scratch folder).
expect_error() {
  local name=$1 pattern=$2 out=$3
  shift 4
  local code=0
  "$@" 2>err || code=$?
  [ "$code" -eq 2 ] || { echo "$name: exit code $code, expected 2"; cat err; exit 1; }
  [ "$(wc -l < err)" -eq 1 ] && grep -q '^brainmatch: error:' err || { echo "$name: not one error line:"; cat err; exit 1; }
  grep -q -- "$pattern" err || { echo "$name: message lacks '$pattern':"; cat err; exit 1; }
  [ ! -e "$out" ] || { echo "$name: wrote $out"; exit 1; }
}
