#!/bin/sh
# test_install: a staged `make install DESTDIR=tmp` (PREFIX /usr/local), examples/embed.c
# built against it with pkg-config alone (shared, then static), run on the installed
# planar18; an installed tool finding its reference walk in share/gaitsim; then
# `make uninstall`, which must leave no file behind. Run from the repository root by make
# test, which sets GAITSIM_MAKE (make with the build's BUILD and MPI).
MAKE_CMD=${GAITSIM_MAKE:-make}
tmp=$(mktemp -d /tmp/gaitsim-install.XXXXXX) || exit 1
trap 'rm -rf "$tmp"' EXIT
P=$tmp/stage/usr/local
pass() { echo "PASS $1"; }
fail() { echo "FAIL $1: $2"; }

if ! $MAKE_CMD --no-print-directory -s install DESTDIR="$tmp/stage" PREFIX=/usr/local > "$tmp/install.log" 2>&1; then
    fail install "make install failed: $(tail -5 "$tmp/install.log")"; exit 1
fi
for f in include/gaitsim.h include/gaitsim/msk.h include/gaitsim/gaitsim_sim_state.h lib/libgaitsim.a \
         lib/libgaitsim.so lib/libgaitsim.so.0 lib/pkgconfig/gaitsim.pc bin/gaitsim-eval \
         share/gaitsim/models/planar18.osim share/gaitsim/data/walk_planar18.mot \
         share/gaitsim/data/controllers/planar18_standard.ckpt; do
    [ -e "$P/$f" ] || { fail install "no $f in the staged tree"; exit 1; }
done
pass install

export PKG_CONFIG_PATH="$P/lib/pkgconfig"
cc -o "$tmp/embed_shared" examples/embed.c $(pkg-config --cflags --libs gaitsim) 2> "$tmp/cc.log" ||
    { fail embed_builds_shared "$(head -5 "$tmp/cc.log")"; exit 1; }
pass embed_builds_shared
libs=$(pkg-config --static --libs gaitsim) # -lgaitsim, taken from libgaitsim.a
cc -o "$tmp/embed_static" examples/embed.c $(pkg-config --cflags gaitsim) ${libs%%-lgaitsim*} \
    -Wl,-Bstatic -lgaitsim -Wl,-Bdynamic ${libs#*-lgaitsim} 2> "$tmp/cc.log" ||
    { fail embed_builds_static "$(head -5 "$tmp/cc.log")"; exit 1; }
if readelf -d "$tmp/embed_static" | grep -q 'libgaitsim'; then
    fail embed_builds_static "the static build still needs libgaitsim.so"
else
    pass embed_builds_static
fi

# The output: ten lines of "t pelvis_y force", pelvis heights finite in (0.3, 1.5) m, a
# real-time factor > 0; the static and shared builds print the same trajectory.
check_embed() { # name binary
    out=$(cd "$tmp" && LD_LIBRARY_PATH="$P/lib" "$2" "$P/share/gaitsim/models/planar18.osim" --random 3 2>&1)
    echo "$out" > "$tmp/$1.out"
    verdict=$(echo "$out" | awk '
        $1 ~ /^[0-9.]+$/ && NF == 3 { n++; if (!($2 > 0.3 && $2 < 1.5)) bad = bad " y=" $2 }
        /^real-time factor:/ { rtf = $3 }
        END { if (n != 10) print "expected 10 samples, got " n + 0;
              else if (bad != "") print "pelvis heights out of range:" bad;
              else if (!(rtf > 0)) print "no real-time factor > 0";
              else print "ok" }')
    if [ "$verdict" = ok ]; then pass "$1"; else fail "$1" "$verdict: $(echo "$out" | tail -3)"; fi
}
check_embed embed_runs_shared "$tmp/embed_shared"
check_embed embed_runs_static "$tmp/embed_static"
if [ "$(grep -v '^real-time' "$tmp/embed_runs_shared.out")" = "$(grep -v '^real-time' "$tmp/embed_runs_static.out")" ]; then
    pass embed_static_equals_shared
else
    fail embed_static_equals_shared "the two builds' trajectories differ"
fi
sed 's/^/    /' "$tmp/embed_runs_shared.out"

# An installed tool, run outside the source tree, finds the reference walk of the
# installed model in share/gaitsim (beside the program, the tree being staged), and in
# GAITSIM_DATADIR when set; a model without one gets an error naming where it looked.
mkdir -p "$tmp/work" "$tmp/alt/data"
eval_run() { # out-dir [env assignment]
    (cd "$tmp/work" && env $2 LD_LIBRARY_PATH="$P/lib" "$P/bin/gaitsim-eval" --model "$P/share/gaitsim/models/planar18.osim" \
        --policy "STD=$P/share/gaitsim/data/controllers/planar18_standard.ckpt" --scenario flat --trials 2 \
        --duration 0.3 --out "$1" > "$1.log" 2>&1)
}
if eval_run "$tmp/out1" && grep -q "\"reference\": \"$P/bin/../share/gaitsim/data/walk_planar18.mot\"" "$tmp/out1/summary.json"; then
    pass installed_tool_finds_its_data
else
    fail installed_tool_finds_its_data "$(tail -3 "$tmp/out1.log")"
fi
cp data/walk_planar18.mot "$tmp/alt/data/"
if eval_run "$tmp/out2" "GAITSIM_DATADIR=$tmp/alt" && grep -q "\"reference\": \"$tmp/alt/data/walk_planar18.mot\"" "$tmp/out2/summary.json"; then
    pass installed_tool_honours_GAITSIM_DATADIR
else
    fail installed_tool_honours_GAITSIM_DATADIR "$(tail -3 "$tmp/out2.log")"
fi
cp "$P/share/gaitsim/models/planar18.osim" "$tmp/work/nowalk.osim"
msg=$(cd "$tmp/work" && LD_LIBRARY_PATH="$P/lib" "$P/bin/gaitsim-eval" --model nowalk.osim --policy "STD=x.ckpt" \
      --scenario flat --out "$tmp/out3" 2>&1); rc=$?
case "$rc:$msg" in
    1:*"data/walk_nowalk.mot not found; looked in"*"beside the program"*) pass missing_data_named ;;
    *) fail missing_data_named "exit $rc: $msg" ;;
esac

if ! $MAKE_CMD --no-print-directory -s uninstall DESTDIR="$tmp/stage" PREFIX=/usr/local > "$tmp/uninstall.log" 2>&1; then
    fail uninstall "make uninstall failed: $(tail -5 "$tmp/uninstall.log")"; exit 1
fi
left=$(find "$tmp/stage" ! -type d)
if [ -z "$left" ] && [ -z "$(find "$tmp/stage/usr/local" -mindepth 1)" ]; then
    pass uninstall_leaves_nothing
else
    fail uninstall_leaves_nothing "left: $left $(find "$tmp/stage/usr/local" -mindepth 1 | head -5)"
fi
