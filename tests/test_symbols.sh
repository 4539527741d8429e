#!/bin/sh
# test_symbols: libgaitsim.so exports only its public API: every exported gs_* function or
# variable is declared in a public header (include/gaitsim/*.h), and nothing else is
# exported but the generated LCM types (gaitsim_*, __gaitsim_*) and dRandInt
# (src/physics/sim_build.c); in the static archive, every other global is gsi_*. Run from
# the repository root (make test sets GAITSIM_BUILD).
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
    echo "FAIL exported_gs_declared: not in a public header (declare it there, or name it gsi_*: src/libgaitsim.map):$undeclared"
# The static archive has no version script: there the rule is the names. Every global the
# library's objects define is public (gs_*, the LCM types, dRandInt) or internal (gsi_*).
a=$BUILD/libgaitsim.a
if [ ! -e "$a" ]; then echo "SKIP archive_names: no $a"; exit 0; fi
bad=$(nm --defined-only -g "$a" | awk 'NF == 3 && $2 ~ /[TDBRVW]/ { print $3 }' |
      grep -v '^gs_\|^gsi_\|^gaitsim_\|^__gaitsim_\|^dRandInt$' | sort -u | tr '\n' ' ')
[ -z "$bad" ] && echo "PASS archive_names" ||
    echo "FAIL archive_names: global without gs_ or gsi_ (make it static or name it gsi_*): $bad"
