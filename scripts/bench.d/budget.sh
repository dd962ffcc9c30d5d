#!/usr/bin/env bash
# Issue 12's budget: no input below 10 MB may make any program use more than 1 GB or 10 s
# before it is refused. Runs the whole bad-input matrix (tests/badinput/badinput.py) plus its
# 'large' class — a 10 MB random input for every program, frame headers claiming 4 GiB and
# 64 MiB payloads, 10 MB of unknown frames, PNG/EXR/recording headers of 20000^2 and 16384^2,
# a model widened to 16384, a TFLite model with 65536^4 tensors, --width/--height 16384,
# networks over and near the 100 M parameter cap — each case under /usr/bin/time. Prints one
# JSON object per program (cases, max RSS, max elapsed and CPU seconds, the worst case of
# each, how many cases over 1 GB or 10 s CPU), then the total. Time is CPU (user + sys): the
# wall clock on a shared machine measures the other users. BUDGET_ONLY=prog,prog limits it
# to some programs, BUDGET_CLASS=large,random to some classes of cases.
set -euo pipefail
root=${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}
out=$(mktemp)
trap 'rm -f "$out"' EXIT
args=(--budget "$out")
[ -n "${BUDGET_ONLY:-}" ] && args+=(--only "$BUDGET_ONLY")
[ -n "${BUDGET_CLASS:-}" ] && args+=(--class "$BUDGET_CLASS")
BIN=${BIN:-$root/bin} AVFACE_ROOT=$root python3 "$root/tests/badinput/badinput.py" "${args[@]}" \
    >"$out.cases" 2>"$out.summary" || true
# the failed cases, if any, as their own lines (a budget run is also a full matrix run)
{ grep '^FAIL' "$out.cases" || true; } | head -20 | python3 -c '
import json, sys
for l in sys.stdin:
    print(json.dumps({"name": "budget", "failed_case": l[5:].strip()[:300]}))'
cat "$out"
rm -f "$out.cases" "$out.summary"
