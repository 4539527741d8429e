#!/bin/sh
# make check-sanitize: runs the whole suite as built in build-sanitize/ with
# -fsanitize=address,undefined (LeakSanitizer on). The tests call the tools as build/<tool>
# from the repository root, so they run from build-sanitize/root/, a tree of links to the
# repository in which build/ is the sanitized build. Any sanitizer report fails its test:
# UBSan halts on the first error; ASan and UBSan exit with status 66, LSan with 23, so that
# a tool's report is never taken for its clean error (status 1 or 2) by the tests.
set -e
B=build-sanitize
mkdir -p "$B/root"
for d in data docs lcm models results scripts tests; do ln -sfn "../../$d" "$B/root/$d"; done
ln -sfn .. "$B/root/build"
ln -sfn ../../shared "$B/shared" # ../shared, as seen from the repository root
cd "$B/root"
# Reports also go to files, one per process: a tool that a test runs and expects to fail
# (exit status != 0) would otherwise hide a leak behind its expected failure.
reports="$(pwd)/../reports"
rm -rf "$reports" && mkdir -p "$reports"
export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_string_checks=1:exitcode=66:log_path=$reports/asan"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=66:log_path=$reports/ubsan"
export LSAN_OPTIONS="suppressions=$(pwd)/tests/lsan.supp:print_suppressions=0"
start=$(date +%s)
status=0
sh scripts/run_tests.sh "$@" || status=$?
n=$(ls "$reports" | wc -l)
if [ "$n" -gt 0 ]; then
    echo "check-sanitize: $n sanitizer report(s) in $reports:"
    for f in "$reports"/*; do echo "== $f"; head -30 "$f"; done
    status=1
fi
echo "check-sanitize: $(($(date +%s) - start)) s, $n sanitizer reports"
exit $status
