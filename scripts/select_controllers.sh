#!/bin/sh
# Chooses the six fine-tuned controllers among the checkpoints the fine-tuning stages of
# scripts/train_study.sh kept (RUN/<stage>/checkpoints/update_N.bin), by the rules of
# data/controllers/README.md, and copies them with the standard to RUN/controllers/:
#   1. every kept checkpoint of ACT, ACT-random and STIF0-3, and the standard, walk TRIALS
#      flat trials of DURATION s at gaitsim-eval --seed 777 (unlike the tables' seeds);
#      eligible in a screen: all trials survived and r_track within 0.02 of the standard's;
#   2. those eligible there walk the same at --seed 778, and those eligible in both the
#      trials of Table 1 (--seed 1), where they must survive all;
#   3. ACT and ACT-random: the best-tracking one (mean of the two screens) whose sum a^2 is at
#      least 25 % and whose thigh and shank coactivation are below the standard's;
#      STIF0-3: of the sets of four ordered STIF0 < STIF1 < STIF2 < STIF3 in hip, knee and
#      ankle stiffness and in thigh and shank coactivation in both screens, the one nearest
#      its targets (the summed mean distance of stiffness_scale x S from the target).
# Screens resume: a checkpoint already in RUN/selection/screen_SEED.txt is not walked again.
# Usage: scripts/select_controllers.sh [MODEL] [RUN_DIR]; environment THREADS (all cores),
# BIN (build), TRIALS (20), DURATION (20). Writes RUN/selection/ (screens, chosen.txt).
set -e
MODEL=${1:-planar18}
RUN=${2:-runs/study_$MODEL}
THREADS=${THREADS:-$(nproc)}
BIN=${BIN:-build}
TRIALS=${TRIALS:-20}
DURATION=${DURATION:-20}
OSIM=models/$MODEL.osim
SEL=$RUN/selection
FINE="ACT ACT-random STIF0 STIF1 STIF2 STIF3"
mkdir -p "$SEL"
[ -f "$RUN/standard2/checkpoint.bin" ] || { echo "select_controllers.sh: no $RUN/standard2/checkpoint.bin" >&2; exit 1; }

# NAME PATH lines: the standard, then each kept checkpoint as STAGE_uN
{
    echo "standard $RUN/standard2/checkpoint.bin"
    for o in $FINE; do
        for f in "$RUN/$o"/checkpoints/update_*.bin; do
            [ -f "$f" ] || { echo "select_controllers.sh: $RUN/$o kept no checkpoints" >&2; exit 1; }
            n=${f##*/update_}; n=${n%.bin}
            echo "${o}_u$(expr "$n" + 0) $f"
        done
    done
} > "$SEL/candidates.txt"

# screen SEED NAMES...: walks the named candidates not yet in screen_SEED.txt, 12 per
# gaitsim-eval call; a line per candidate: name survived trials r_track sum_a2 K_hip K_knee
# K_ankle ci_thigh ci_shank (means over the trials)
screen() {
    seed=$1; shift
    out=$SEL/screen_$seed.txt
    touch "$out"
    todo=""
    for n in "$@"; do grep -q "^$n " "$out" || todo="$todo $n"; done
    set -- $todo
    chunk=0
    while [ $# -gt 0 ]; do
        pols=""
        for k in 1 2 3 4 5 6 7 8 9 10 11 12; do
            [ $# -gt 0 ] || break
            pols="$pols --policy $1=$(awk -v n="$1" '$1 == n { print $2 }' "$SEL/candidates.txt")"
            shift
        done
        d=$SEL/eval_${seed}_$chunk; chunk=$((chunk + 1))
        rm -rf "$d"
        # shellcheck disable=SC2086
        "$BIN/gaitsim-eval" --model "$OSIM" $pols --scenario flat --trials "$TRIALS" --duration "$DURATION" \
            --seed "$seed" --threads "$THREADS" --out "$d" > "$d.log" 2>&1 ||
            { cat "$d.log" >&2; echo "select_controllers.sh: the screen at seed $seed failed" >&2; exit 1; }
        awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
            { k = $(c["controller"]); if (!(k in n)) order[++m] = k; n[k]++; s[k] += $(c["survived"])
              r[k] += $(c["r_track"]); a[k] += $(c["mean_sq_activation"]); h[k] += $(c["stiffness_hip"])
              kn[k] += $(c["stiffness_knee"]); an[k] += $(c["stiffness_ankle"]); t[k] += $(c["ci_thigh"])
              sh[k] += $(c["ci_shank"]) }
            END { for (i = 1; i <= m; i++) { k = order[i]
                printf "%s %d %d %.6g %.6g %.6g %.6g %.6g %.6g %.6g\n", k, s[k], n[k], r[k] / n[k], a[k] / n[k],
                    h[k] / n[k], kn[k] / n[k], an[k] / n[k], t[k] / n[k], sh[k] / n[k] } }' "$d/trials.csv" >> "$out"
        rm -rf "$d"
    done
}
# eligible SEED: the candidates of screen_SEED.txt that survived every trial and tracked
# within 0.02 of the standard (NaN coactivation, from too few steps, is not eligible)
eligible() {
    awk '$1 == "standard" { std = $4 } { line[NR] = $0 }
        END { for (i = 1; i <= NR; i++) { split(line[i], f, " ")
            if (f[1] != "standard" && f[2] == f[3] && f[4] >= std - 0.02 && f[9] != "nan" && f[10] != "nan") print f[1] } }' \
        "$SEL/screen_$1.txt"
}

screen 777 $(awk '{ print $1 }' "$SEL/candidates.txt")
screen 778 standard $(eligible 777)
both=$(eligible 777 | while read -r n; do eligible 778 | grep -qx "$n" && echo "$n"; done)
screen 1 $both
awk '$2 == $3 { print $1 }' "$SEL/screen_1.txt" > "$SEL/survive_1.txt"
for n in $both; do grep -qx "$n" "$SEL/survive_1.txt" && echo "$n"; done > "$SEL/eligible.txt"

# the rules of step 3 over screen_777.txt (A) and screen_778.txt (B)
SCALE=$(awk -F' = ' '$1 == "stiffness_scale" { print $2 }' "$RUN/STIF1/config.txt")
awk -v scale="$SCALE" '
    FILENAME ~ /eligible/ { ok[$1] = 1; next }
    { f = FILENAME ~ /screen_778/ ? "B" : "A"
      for (i = 4; i <= 10; i++) v[f, $1, i] = $i }
    function obj(n) { return substr(n, 1, match(n, /_u[0-9]+$/) - 1) }
    function P(n, i) { return (v["A", n, i] + v["B", n, i]) / 2 }
    function below(a, b,   f, i) {
        for (f = 0; f < 2; f++) for (i = 6; i <= 10; i++)
            if (!(v[f ? "B" : "A", a, i] < v[f ? "B" : "A", b, i])) return 0
        return 1 }
    function dist(n, target,   i, d, e) {
        d = 0
        for (i = 0; i < 3; i++) { e = P(n, 6 + i) * s[i + 1] - target; d += e < 0 ? -e : e }
        return d / 3 }
    END {
        split(scale, s, ",")
        for (n in ok) { o = obj(n); cnt[o]++; L[o, cnt[o]] = n }
        for (k = 1; k <= 2; k++) {
            o = k == 1 ? "ACT" : "ACT-random"; best = ""
            for (i = 1; i <= cnt[o]; i++) { n = L[o, i]
                if (P(n, 5) <= 0.75 * P("standard", 5) && P(n, 9) < P("standard", 9) && P(n, 10) < P("standard", 10) &&
                    (best == "" || P(n, 4) > P(best, 4))) best = n }
            print o, (best == "" ? "none" : best) }
        bestd = -1
        for (a = 1; a <= cnt["STIF0"]; a++) for (b = 1; b <= cnt["STIF1"]; b++) {
            n0 = L["STIF0", a]; n1 = L["STIF1", b]
            if (!below(n0, n1)) continue
            for (c = 1; c <= cnt["STIF2"]; c++) { n2 = L["STIF2", c]
                if (!below(n1, n2)) continue
                for (d = 1; d <= cnt["STIF3"]; d++) { n3 = L["STIF3", d]
                    if (!below(n2, n3)) continue
                    t = dist(n0, 0) + dist(n1, 5) + dist(n2, 7.5) + dist(n3, 10)
                    if (bestd < 0 || t < bestd) { bestd = t; pick = n0 " " n1 " " n2 " " n3 } } } }
        split(bestd < 0 ? "none none none none" : pick, q, " ")
        for (i = 1; i <= 4; i++) print "STIF" (i - 1), q[i]
    }' "$SEL/eligible.txt" "$SEL/screen_777.txt" "$SEL/screen_778.txt" > "$SEL/chosen.txt"

missing=$(awk '$2 == "none" { printf " %s", $1 }' "$SEL/chosen.txt")
[ -z "$missing" ] || { echo "select_controllers.sh: no checkpoint meets the rules for:$missing ($SEL)" >&2; exit 1; }
mkdir -p "$RUN/controllers"
cp "$RUN/standard2/checkpoint.bin" "$RUN/controllers/${MODEL}_standard.ckpt"
while read -r o n; do
    cp "$(awk -v n="$n" '$1 == n { print $2 }' "$SEL/candidates.txt")" "$RUN/controllers/${MODEL}_$o.ckpt"
    echo "select_controllers.sh: $o = $n"
done < "$SEL/chosen.txt"
