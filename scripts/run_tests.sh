#!/bin/sh
# Runs every test program given, from the repository root, and sums their results.
# A test program prints one "PASS name" or "FAIL name" line per test; a program that
# exits non-zero without printing FAIL (a crash, say) counts as one failed test.
passed=0; failed=0
for t in "$@"; do
    out=$("$t" 2>&1); rc=$?
    printf '%s\n' "$out"
    p=$(printf '%s\n' "$out" | grep -c '^PASS ')
    f=$(printf '%s\n' "$out" | grep -c '^FAIL ')
    if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
        echo "FAIL $t (exit status $rc)"; f=1
    fi
    passed=$((passed + p)); failed=$((failed + f))
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
