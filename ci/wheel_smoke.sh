#!/usr/bin/env bash
# A user's install: build a wheel, install it (not editable) in a fresh venv and use it
# from a folder outside the checkout: build and validate the FMUs, run one where flexfmu
# is not importable, fly traj1 for 2 s, record a bench run and diagnose it.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
PY="${PYTHON:-python3}"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/flexfmu-wheel-XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
# one venv, not two: it builds the wheel (pip wheel: setuptools in pip's own isolated build
# env, as python -m build did in a second venv with build installed) and then installs it
"$PY" -m venv "$WORK/venv"
"$WORK/venv/bin/pip" -q wheel --no-deps -w "$WORK/dist" "$ROOT"
"$WORK/venv/bin/pip" -q install "$WORK"/dist/flexfmu-*.whl
cd "$WORK" && mkdir user && cd user
export FLEXFMU_CACHE="$WORK/cache"
FLEX="$WORK/venv/bin/flexfmu"
"$FLEX" build --out fmus > built.txt
test "$(wc -l < built.txt)" -ge 15
"$WORK/venv/bin/python" "$ROOT/ci/check_fmus.py" fmus
"$FLEX" run traj1 --stop 2 --no-reference --out t1 2>/dev/null | tail -1
test -s t1/results.csv && test -s t1/flight_path.png
"$FLEX" bench --profile sine --sensor hysteresis --stop 20 --out rec
"$FLEX" diagnose rec/bench_sine_hysteresis.csv --out diag
grep -q '"cause": "hysteresis"' diag/diagnosis.json
"$FLEX" characterise rec/bench_sine_hysteresis.csv --out ch > /dev/null
"$FLEX" export-ssp traj3 --out t3.ssp > /dev/null
"$FLEX" sweep bench --param arm.K=50,83.9 --stop 0.2 --workers 1 --out sw > /dev/null
test -s sw/sweep.csv
echo "wheel smoke: OK (installed $(ls "$WORK"/dist), ran from $WORK/user)"
