#!/bin/sh
# test_python.sh: the Python package python/ (docs/python.md) in a venv it makes under
# build/ (kept and reused): numpy and gymnasium from PyPI at pinned versions, then
# `pip install ./python` from this tree, then tests/test_python.py against
# build/libgaitsim.so and tests/gym_trace.c. Prints PASS/FAIL/SKIP lines (scripts/run_tests.sh);
# SKIP when the venv cannot be made or PyPI cannot be reached.
cd "$(dirname "$0")/.." || exit 1
BUILD=${GAITSIM_BUILD:-${BUILD:-build}}
VENV=$BUILD/python-venv
PINS="numpy==2.2.6 gymnasium==1.1.1 setuptools==75.8.0"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1

if [ ! -f "$BUILD/libgaitsim.so" ] || [ ! -x "$BUILD/tests/gym_trace" ]; then
    make --no-print-directory -s BUILD="$BUILD" build-shared "$BUILD/tests/gym_trace" >/dev/null 2>&1 ||
        { echo "FAIL python_package (cannot build $BUILD/libgaitsim.so and $BUILD/tests/gym_trace)"; exit 1; }
fi
if ! "$VENV/bin/python" -c "import numpy, gymnasium, setuptools; assert numpy.__version__ == '2.2.6' and gymnasium.__version__ == '1.1.1' and setuptools.__version__ == '75.8.0'" 2>/dev/null; then
    rm -rf "$VENV"
    if ! python3 -m venv "$VENV" >/dev/null 2>&1; then
        echo "  python3 -m venv failed (python3-venv missing?)"; echo "SKIP python_package"; exit 0
    fi
    # shellcheck disable=SC2086
    if ! out=$(timeout 600 "$VENV/bin/pip" install -q $PINS 2>&1); then
        rm -rf "$VENV"
        echo "  pip install $PINS failed (PyPI unreachable?): $(printf '%s' "$out" | tail -n 1)"
        echo "SKIP python_package"; exit 0
    fi
fi
# this tree's package, built without fetching setuptools (the venv's own is used)
if ! out=$("$VENV/bin/pip" install -q --no-deps --no-build-isolation --force-reinstall ./python 2>&1); then
    printf '%s\n' "$out" | tail -n 5; echo "FAIL python_install"; exit 1
fi
echo "PASS python_install"
rm -rf python/build python/gaitsim.egg-info
GAITSIM_LIBRARY=$PWD/$BUILD/libgaitsim.so GAITSIM_TRACE=$PWD/$BUILD/tests/gym_trace exec "$VENV/bin/python" tests/test_python.py
