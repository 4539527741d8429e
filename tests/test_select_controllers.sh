#!/bin/sh
# test_select_controllers: scripts/select_controllers.sh applies the selection rules of
# data/controllers/README.md to screens written here by hand (so no trial is walked: BIN
# points nowhere), whose answer is known by construction: the best-tracking ACT fails the
# activation rule, the best-tracking ACT-random fell once, the STIF0 nearest its target
# falls in Table 1's trials, and the STIF2 nearest its target is out of order in the second
# screen. Run from the repository root by make test.
tmp=$(mktemp -d /tmp/gaitsim-select.XXXXXX) || exit 1
trap 'rm -rf "$tmp"' EXIT
R=$tmp/run
mkdir -p "$R/standard2" "$R/STIF1" "$R/selection"
echo standard > "$R/standard2/checkpoint.bin"
echo "stiffness_scale = 10,10,10" > "$R/STIF1/config.txt"
# name survived trials r_track sum_a2 K_hip K_knee K_ankle ci_thigh ci_shank (seed 777)
cat > "$tmp/screen" <<'EOF'
standard 20 20 0.97 4.0 0.6 0.5 0.4 62 46
ACT_u10 20 20 0.975 2.5 0.3 0.3 0.2 60 40
ACT_u20 20 20 0.98 3.5 0.3 0.3 0.2 60 40
ACT_u30 20 20 0.96 2.0 0.3 0.3 0.2 60 40
ACT-random_u10 20 20 0.96 2.8 0.3 0.3 0.2 61 45
ACT-random_u20 19 20 0.99 2.8 0.3 0.3 0.2 61 45
STIF0_u10 20 20 0.97 3.0 0.1 0.1 0.1 58 38
STIF0_u20 20 20 0.97 3.0 0.05 0.05 0.05 57 37
STIF1_u10 20 20 0.97 3.5 0.5 0.5 0.5 60 40
STIF1_u20 20 20 0.97 3.5 0.45 0.45 0.45 59 39
STIF2_u10 20 20 0.97 3.8 0.75 0.75 0.75 63 44
STIF2_u20 20 20 0.97 3.8 0.7 0.7 0.7 62 43
STIF3_u10 20 20 0.97 4.0 1.0 1.0 1.0 65 47
EOF
for o in ACT ACT-random STIF0 STIF1 STIF2 STIF3; do
    mkdir -p "$R/$o/checkpoints"
    for u in 10 20 30; do
        grep -q "^${o}_u$u " "$tmp/screen" && echo "${o}_u$u" > "$R/$o/checkpoints/update_0000$u.bin"
    done
done
cp "$tmp/screen" "$R/selection/screen_777.txt"
sed 's/^STIF2_u10 .*/STIF2_u10 20 20 0.97 3.8 0.75 0.75 0.75 58 44/' "$tmp/screen" > "$R/selection/screen_778.txt"
sed 's/^STIF0_u20 20 /STIF0_u20 19 /' "$tmp/screen" > "$R/selection/screen_1.txt"

if ! BIN=/nonexistent THREADS=1 sh scripts/select_controllers.sh planar18 "$R" > "$tmp/out" 2>&1; then
    echo "FAIL select_controllers_applies_the_rules: the script failed: $(tail -3 "$tmp/out")"; exit 1
fi
want="ACT ACT_u10
ACT-random ACT-random_u10
STIF0 STIF0_u10
STIF1 STIF1_u10
STIF2 STIF2_u20
STIF3 STIF3_u10"
if [ "$(cat "$R/selection/chosen.txt")" != "$want" ]; then
    echo "FAIL select_controllers_applies_the_rules: chose"; cat "$R/selection/chosen.txt"; echo "instead of"
    echo "$want"; exit 1
fi
for o in ACT ACT-random STIF0 STIF1 STIF2 STIF3; do
    n=$(awk -v o="$o" '$1 == o { print $2 }' "$R/selection/chosen.txt")
    [ "$(cat "$R/controllers/planar18_$o.ckpt")" = "$n" ] ||
        { echo "FAIL select_controllers_applies_the_rules: controllers/planar18_$o.ckpt is not $n"; exit 1; }
done
[ "$(cat "$R/controllers/planar18_standard.ckpt")" = standard ] ||
    { echo "FAIL select_controllers_applies_the_rules: the standard was not copied"; exit 1; }
echo "PASS select_controllers_applies_the_rules"

# no ordered set: a clear error that names the objectives, and no controllers written
rm -rf "$R/controllers"
sed -i 's/^STIF3_u10 .*/STIF3_u10 20 20 0.97 4.0 1.0 1.0 1.0 61 47/' "$R/selection/screen_777.txt"
if BIN=/nonexistent THREADS=1 sh scripts/select_controllers.sh planar18 "$R" > "$tmp/out" 2>&1 ||
   ! grep -q "no checkpoint meets the rules for: STIF0 STIF1 STIF2 STIF3" "$tmp/out" || [ -d "$R/controllers" ]; then
    echo "FAIL select_controllers_says_when_no_set_is_ordered: $(tail -2 "$tmp/out")"; exit 1
fi
echo "PASS select_controllers_says_when_no_set_is_ordered"
