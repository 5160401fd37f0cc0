# Shared by the command-line tests: `expect NAME EXIT_CODE PATTERN -- command...` runs the command and
# checks its exit code and that its output matches PATTERN; `fail` counts a failure.
failures=0
fail() { echo "FAIL $*"; failures=$((failures + 1)); }
expect() {
  local name=$1 code=$2 pattern=$3
  shift 4
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if [ "$rc" -ne "$code" ] || ! grep -q -- "$pattern" <<<"$out"; then
    fail "$name: exit $rc (wanted $code), output:"
    echo "$out" | sed 's/^/    /'
  else
    echo "ok   $name"
  fi
}
