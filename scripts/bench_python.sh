#!/bin/sh
# bench_python.sh: environment steps/s through the Python package (bench/python_steps.py):
# gaitsim's Planar18Walk-v0 and FullBody92Walk-v0, single and vector (1 and 2 threads),
# then MyoSuite's myoLegWalk-v0 in the same run when `pip install myosuite` works in a venv
# of its own (build/bench-myosuite-venv; tried once, the failure kept in
# build/bench-myosuite-pip.log). Figures, not pass/fail; docs/python.md has a table.
#   sh scripts/bench_python.sh [SECONDS_PER_RUN [RUNS]]
cd "$(dirname "$0")/.." || exit 1
BUILD=${BUILD:-build}
SECONDS_PER_RUN=${1:-3}
RUNS=${2:-5}
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
make --no-print-directory -s shared >/dev/null || exit 1
# the test's venv (tests/test_python.sh makes it) with this tree's package
sh tests/test_python.sh >/dev/null 2>&1
VENV=$BUILD/python-venv
[ -x "$VENV/bin/python" ] || { echo "bench_python: no venv ($VENV): PyPI unreachable?"; exit 1; }
"$VENV/bin/pip" install -q --no-deps --no-build-isolation --force-reinstall ./python >/dev/null 2>&1 || exit 1
rm -rf python/build python/gaitsim.egg-info
echo "== gaitsim ($(date -u +%Y-%m-%d), $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg))"
GAITSIM_LIBRARY=$PWD/$BUILD/libgaitsim.so "$VENV/bin/python" bench/python_steps.py gaitsim --seconds "$SECONDS_PER_RUN" --runs "$RUNS"

MYO=$BUILD/bench-myosuite-venv
LOG=$BUILD/bench-myosuite-pip.log
echo "== MyoSuite"
if [ ! -x "$MYO/bin/python" ] && [ ! -f "$LOG" ]; then
    python3 -m venv "$MYO" && timeout 900 "$MYO/bin/pip" install myosuite >"$LOG" 2>&1
    echo "rc=$?" >>"$LOG"
fi
if "$MYO/bin/python" -c "import myosuite" >/dev/null 2>&1; then
    "$MYO/bin/python" bench/python_steps.py myosuite --seconds "$SECONDS_PER_RUN" --runs "$RUNS" 2>&1 | grep -v "^\s*$"
else
    echo "myosuite could not be installed or imported (see $LOG): no figure measured in this run"
fi
