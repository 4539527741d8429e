#!/bin/sh
# The seven controllers of the paper's experiment from scratch (docs/training.md, "The
# study's controllers"; data/controllers/README.md has what each shipped one cost):
#   stage1    standard, 1 s episodes (64 envs x 100 steps), MLP 256-128, lr 3e-4, seed 1
#   stage2    standard, the paper's 2 s episodes (64 x 200), from stage1, seed 3
#   stage3    8 s episodes (32 x 800) with the reference inputs (reference_obs = 1: the
#             phase of the reference and the mass-centre lag), from stage2, lr 2e-4, seed 11
#   standard  the trials' 20 s episodes (16 x 2000), from stage3, lr 2e-4, seed 12: over 8 s
#             episodes the controller learnt to catch up a lagging mass centre but overshot
#             beyond 8 s, where it had never been (docs/training.md)
#   standard2 the same episodes at lr 1e-4, from standard, seed 13: the shipped standard; its
#             left knee now reaches the reference's swing flexion (RMS 6.6 -> 5.7 deg)
#   ACT, STIF0-3, ACT-random: Table 3's objectives fine-tuned from standard2 (10 s episodes,
#             8 x 1000, lr 2e-4), with r_A and r_S scaled onto this model by the rule below,
#             in two stages (push, then polish: below). The push: ACT and ACT-random weights
#             0.7, 0.3, 0 (the paper: 0.9, 0.1, 0; with its weights and no push ACT lowered
#             sum a^2 by 3 % in 72 updates: docs/task.md); STIF weights 0.7, 0, 0.3 (the
#             paper: 0.9, 0.05, 0.05; with r_A in, all four lost stiffness and no order
#             appeared), r_S on the stiffness averaged over 0.5 s.
# The scaling rule (docs/task.md, "Learnable forms of r_A and r_S"), from a flat-ground
# evaluation of the standard controller (10 trials x 20 s):
#   activation_scale = the standard's mean sum_i a_i^2, so r_A = exp(-1) at the standard;
#   stiffness_scale  = 8.0 / the standard's mean stiffness per joint (N m/deg), so the
#                      standard's hip, knee and ankle count as the paper's ACT knee, 8.0;
#   stiffness_window = 0.5 s; stiffness_tolerance = 12 (STIF0 starts from STIF1, 5 units
#                      from its target 0: r_S = 0.6 there; from the standard, 8 units away,
#                      it was 0.04 and did not move).
# Every stage resumes where it stopped (gaitsim-train --resume) when rerun, and prints its
# wall time. Usage: scripts/train_study.sh [MODEL] [RUN_DIR]; environment THREADS (all
# cores), STAGE1_UPDATES (700), STAGE2_UPDATES (1242), STAGE3_UPDATES (73), STANDARD_UPDATES
# (135), STANDARD2_UPDATES (40), FINE_TUNE_UPDATES (one count for every fine-tuning stage;
# by default the shipped counts below).
set -e
MODEL=${1:-planar18}
RUN=${2:-runs/study_$MODEL}
THREADS=${THREADS:-$(nproc)}
BIN=${BIN:-build}
OSIM=models/$MODEL.osim
mkdir -p "$RUN/controllers"

now() { date +%s; }
# train NAME UPDATES ARGS...: a fresh run into RUN/NAME, or the rest of an interrupted one
train() {
    name=$1 updates=$2; shift 2
    t0=$(now)
    if [ -f "$RUN/$name/checkpoint.bin" ]; then
        "$BIN/gaitsim-train" --resume "$RUN/$name" --updates "$updates" --threads "$THREADS" >> "$RUN/$name.log" 2>&1
    else
        "$BIN/gaitsim-train" --model "$OSIM" --out "$RUN/$name" --updates "$updates" --threads "$THREADS" "$@" \
            > "$RUN/$name.log" 2>&1
    fi
    tail -n 1 "$RUN/$name.log"
    echo "== $name: $(( $(now) - t0 )) s wall this time ($(tail -n 1 "$RUN/$name/progress.csv" | cut -d, -f2) samples)"
}

train stage1 "${STAGE1_UPDATES:-700}" --envs 64 --steps-per-env 100 --hidden 256,128 --lr 3e-4 \
    --checkpoint-every 20 --seed 1
train stage2 "${STAGE2_UPDATES:-1242}" --init "$RUN/stage1/checkpoint.bin" --envs 64 --steps-per-env 200 \
    --lr 3e-4 --checkpoint-every 10 --seed 3
train stage3 "${STAGE3_UPDATES:-73}" --init "$RUN/stage2/checkpoint.bin" --reference-obs 1 --episode-s 8 \
    --envs 32 --steps-per-env 800 --lr 2e-4 --checkpoint-every 5 --seed 11
train standard "${STANDARD_UPDATES:-135}" --init "$RUN/stage3/checkpoint.bin" --reference-obs 1 --episode-s 20 \
    --envs 16 --steps-per-env 2000 --lr 2e-4 --checkpoint-every 3 --seed 12
# the same at half the learning rate: the left knee's swing flexion (RMS 6.6 -> 5.7 deg)
train standard2 "${STANDARD2_UPDATES:-40}" --init "$RUN/standard/checkpoint.bin" --reference-obs 1 --episode-s 20 \
    --envs 16 --steps-per-env 2000 --lr 1e-4 --checkpoint-every 10 --seed 13
cp "$RUN/standard2/checkpoint.bin" "$RUN/controllers/${MODEL}_standard.ckpt"

# the scaling rule: the standard controller's own activations and stiffness on flat ground
"$BIN/gaitsim-eval" --model "$OSIM" --policy "standard=$RUN/controllers/${MODEL}_standard.ckpt" --scenario flat \
    --trials 10 --duration 20 --threads "$THREADS" --out "$RUN/standard_flat" > "$RUN/standard_flat.log" 2>&1
# mean of the named columns of trials.csv over the trials where they are finite
column_means() {
    awk -F, -v want="$*" 'NR == 1 { n = split(want, w, " "); for (i = 1; i <= NF; i++) col[$i] = i; next }
        { for (k = 1; k <= n; k++) { v = $(col[w[k]]); if (v != "nan") { s[k] += v; c[k]++ } } }
        END { for (k = 1; k <= n; k++) printf "%s%.6g", (k > 1 ? " " : ""), s[k] / c[k]; print "" }' \
        "$RUN/standard_flat/trials.csv"
}
set -- $(column_means mean_sq_activation stiffness_hip stiffness_knee stiffness_ankle)
ACT_SCALE=$1
STIFF_SCALE=$(awk -v h="$2" -v k="$3" -v a="$4" 'BEGIN { printf "%.6g,%.6g,%.6g", 8 / h, 8 / k, 8 / a }')
echo "== scaling rule: activation_scale $ACT_SCALE (the standard's sum a^2), stiffness_scale $STIFF_SCALE" \
    "(8 N m/deg over its hip, knee, ankle stiffness $2, $3, $4 N m/deg)"
SCALES="--activation-scale $ACT_SCALE --stiffness-scale $STIFF_SCALE --stiffness-window 0.5"

# Fine-tuning is a push toward the objective (weights 0.7 on r_track, 0.3 on the objective's
# reward), then for ACT and ACT-random a polish with the tracking weight raised again (0.9),
# which won back the tracking the push had cost while the objective held (ACT went on
# lowering its activations). STIF0 is pushed from a polish (0.85, 0, 0.15) of a first STIF1
# push (seed 32), already the least stiff: from the standard, r_S toward 0 lowered the hip
# stiffness too slowly to pass STIF1's. STIF1 is a longer push of its own (seed 38): the
# seed-32 lineage held a thigh coactivation above STIF2's and STIF3's. STIF3 is a gentler
# push (0.8, 0, 0.2): with 0.7, 0, 0.3 (seeds 34-36) its stiffer checkpoints fell in some
# flat trials. Every stage's checkpoints (every 10 updates) were screened on 20 flat trials
# x 20 s at gaitsim-eval --seed 777 (unlike the tables' seeds; the first runs only when they
# had survived 4 such trials at 0.95 or better), and those eligible there again at --seed
# 778. Eligible are those that survived all 20 of a screen and tracked within 0.02 of the
# standard's in it. For ACT and ACT-random the shipped one is the best-tracking eligible one
# whose sum a^2 is at least 25 % and whose thigh and shank coactivation are below the
# standard's;
# for STIF0-3, of the sets of four ordered STIF0 < STIF1 < STIF2 < STIF3 in hip, knee and
# ankle stiffness and in thigh and shank coactivation in both screens, and whose four also
# survive Table 1's 20 flat trials (--seed 1), the set nearest its targets (the summed mean
# distance of the scaled stiffness from each target).
# data/controllers/README.md has the screens. scripts/select_controllers.sh applies these
# rules to the checkpoints every stage keeps (every 10 updates, up to the count of the
# screened range below; the shipped checkpoints' updates are in the README), so a run from
# scratch, whose bits differ from the shipped runs' once the code's rounding has changed,
# is chosen from as they were. FINE_TUNE_UPDATES, when set, is one update count for every
# stage.
# fine_tune NAME FROM UPDATES SEED OBJECTIVE KEYS...
fine_tune() {
    name=$1 from=$2 updates=${FINE_TUNE_UPDATES:-$3} seed=$4 objective=$5; shift 5
    train "$name" "$updates" --objective "$objective" "$@" $SCALES --init "$from" --reference-obs 1 --episode-s 10 \
        --envs 8 --steps-per-env 1000 --lr 2e-4 --checkpoint-every 10 --keep-checkpoints 1 --seed "$seed"
}
STD=$RUN/standard2/checkpoint.bin
PUSH_STIF="--weights 0.7,0,0.3 --stiffness-tolerance 12"
fine_tune ACT_push "$STD" 130 21 ACT --weights 0.7,0.3,0
fine_tune ACT "$RUN/ACT_push/checkpoint.bin" 190 51 ACT --weights 0.9,0.1,0
fine_tune ACT-random_push "$STD" 140 26 ACT-random --weights 0.7,0.3,0
fine_tune ACT-random "$RUN/ACT-random_push/checkpoint.bin" 400 52 ACT-random --weights 0.9,0.1,0
# STIF0's start: update 100 of a polish of the seed-32 STIF1 push
fine_tune STIF1_push "$STD" 120 32 STIF1 $PUSH_STIF
fine_tune STIF1_polish "$RUN/STIF1_push/checkpoint.bin" 100 53 STIF1 --weights 0.85,0,0.15 --stiffness-tolerance 12
fine_tune STIF0 "$RUN/STIF1_polish/checkpoint.bin" 260 57 STIF0 $PUSH_STIF
fine_tune STIF1 "$STD" 400 38 STIF1 $PUSH_STIF
fine_tune STIF2 "$STD" 110 33 STIF2 $PUSH_STIF
fine_tune STIF3 "$STD" 60 37 STIF3 --weights 0.8,0,0.2 --stiffness-tolerance 12
t0=$(now)
BIN="$BIN" THREADS="$THREADS" sh scripts/select_controllers.sh "$MODEL" "$RUN"
echo "== selection: $(( $(now) - t0 )) s wall"
echo "train_study.sh: the seven controllers are in $RUN/controllers/"
