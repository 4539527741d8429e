#!/bin/sh
# test_symbols: libgaitsim.so exports only its public API: every exported gs_* function or
# variable is declared in a public header (include/gaitsim/*.h), and nothing else is
# exported but the generated LCM types (gaitsim_*, __gaitsim_*) and dRandInt
# (src/physics/sim_build.c). Run from the repository root (make test sets GAITSIM_BUILD).
BUILD=${GAITSIM_BUILD:-build}
so=$BUILD/libgaitsim.so
if [ ! -e "$so" ]; then echo "SKIP exported_symbols: no $so"; exit 0; fi
syms=$(nm -D --defined-only "$so" | awk '$2 != "A" { sub(/@.*/, "", $3); print $3 }')
other=$(echo "$syms" | grep -v '^gs_\|^gaitsim_\|^__gaitsim_\|^dRandInt$' | tr '\n' ' ')
undeclared=""
for s in $(echo "$syms" | grep '^gs_'); do
    grep -qw "$s" include/gaitsim/*.h || undeclared="$undeclared $s"
done
n=$(echo "$syms" | wc -l)
[ -z "$other" ] && echo "PASS exported_only_api ($n symbols)" || echo "FAIL exported_only_api: also exported: $other"
[ -z "$undeclared" ] && echo "PASS exported_gs_declared" ||
    echo "FAIL exported_gs_declared: not in a public header (add to src/libgaitsim.map's local list):$undeclared"
