#!/bin/sh
# The experiment of Koo, Hwangbo & Koo, Sci Rep 2023, on the shipped controllers:
#   Table 1 and Fig 1  flat ground (mu 0.8), the seven controllers, 20 trials x 20 s
#   Table 2A           slippery ground (5 m run-in at mu 0.8, then mu 0.20-0.40), ACT, STIF0-3
#                      and ACT-random, 100 trials x 20 s per friction
#   Table 2B           uneven ground (5 m flat, then Perlin terrain of height scale
#                      0.01-0.04 m), ACT and STIF0-3, 10 trials x 20 s per scale
#   Fig 2              stiffness and coactivation on flat ground against slippery survival
# into results/<model>/ (docs/results.md explains every file), with the chi-squared tests
# and the post-hoc ranking beside the paper's.
#
# Usage: scripts/reproduce_paper.sh [--train] [--quick] [MODEL]
#   MODEL    planar18 (default) or another model of models/ with controllers
#            data/controllers/<MODEL>_{standard,ACT,STIF0,STIF1,STIF2,STIF3,ACT-random}.ckpt
#   --train  first make all seven controllers from scratch with the committed recipe
#            (scripts/train_study.sh: resumable, all cores, each stage's time printed) in
#            runs/study_<MODEL>/, and evaluate those instead of the shipped ones
#   --quick  4 / 4 / 2 trials of 10 s instead of 20 / 100 / 10 of 20 s (make run uses it)
# Environment: THREADS (all cores), OUT (results/<MODEL>), SEED (1), CONTROLLERS (the
# folder of the checkpoints; data/controllers, or runs/study_<MODEL>/controllers with --train).
set -e
TRAIN=0
QUICK=0
MODEL=planar18
for a in "$@"; do
    case "$a" in
    --train) TRAIN=1 ;;
    --quick) QUICK=1 ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    -*) echo "reproduce_paper.sh: unknown option $a (see --help)" >&2; exit 2 ;;
    *) MODEL=$a ;;
    esac
done
THREADS=${THREADS:-$(nproc)}
OUT=${OUT:-results/$MODEL}
SEED=${SEED:-1}
BIN=${BIN:-build}
OSIM=models/$MODEL.osim
[ -f "$OSIM" ] || { echo "reproduce_paper.sh: no model $OSIM" >&2; exit 2; }

now() { date +%s; }
T_ALL=$(now)
if [ $TRAIN = 1 ]; then
    sh scripts/train_study.sh "$MODEL" "runs/study_$MODEL"
    CTRL_DIR=${CONTROLLERS:-runs/study_$MODEL/controllers}
else
    CTRL_DIR=${CONTROLLERS:-data/controllers}
fi

ALL="standard ACT STIF0 STIF1 STIF2 STIF3 ACT-random"
missing=""
for c in $ALL; do [ -f "$CTRL_DIR/${MODEL}_$c.ckpt" ] || missing="$missing $c"; done
if [ -n "$missing" ]; then
    echo "reproduce_paper.sh: $CTRL_DIR has no ${MODEL} controller for:$missing" >&2
    echo "  make them with: scripts/reproduce_paper.sh --train $MODEL (hours; docs/training.md)" >&2
    exit 1
fi
policies() { for c in "$@"; do printf ' --policy %s=%s' "$c" "$CTRL_DIR/${MODEL}_$c.ckpt"; done; }

if [ $QUICK = 1 ]; then
    N_FLAT=4 N_SLIP=4 N_UNEVEN=2 DUR=10
else
    N_FLAT=20 N_SLIP=100 N_UNEVEN=10 DUR=20
fi
mkdir -p "$OUT"
EVAL="$BIN/gaitsim-eval --model $OSIM --threads $THREADS --seed $SEED --duration $DUR"

run_stage() { # name, then the command; prints its wall time, keeps its output in OUT/name.txt
    name=$1; shift
    t0=$(now)
    echo "== $name"
    # the tools' progress bars redraw with carriage returns: keep the text, not the bars
    status=0
    "$@" > "$OUT/$name.raw" 2>&1 || status=$?
    tr '\r' '\n' < "$OUT/$name.raw" | grep -v '^\[' > "$OUT/$name.txt"
    rm -f "$OUT/$name.raw"
    [ $status = 0 ] || { cat "$OUT/$name.txt" >&2; echo "reproduce_paper.sh: $name failed ($status)" >&2; exit 1; }
    sed -n '1,60p' "$OUT/$name.txt"
    echo "   $name: $(( $(now) - t0 )) s wall"
}

# shellcheck disable=SC2046
run_stage flat $EVAL $(policies $ALL) --scenario flat --trials $N_FLAT --out "$OUT/flat"
# shellcheck disable=SC2046
run_stage slippery $EVAL $(policies ACT STIF0 STIF1 STIF2 STIF3 ACT-random) --scenario slippery \
    --trials $N_SLIP --out "$OUT/slippery"
# shellcheck disable=SC2046
run_stage uneven $EVAL $(policies ACT STIF0 STIF1 STIF2 STIF3) --scenario uneven --trials $N_UNEVEN \
    --out "$OUT/uneven"
run_stage report "$BIN/gaitsim-report" --flat "$OUT/flat" --slippery "$OUT/slippery" --uneven "$OUT/uneven" \
    --paper-slippery data/paper_slippery_survival.csv --paper-uneven data/paper_uneven_survival.csv --out "$OUT"
echo
echo "reproduce_paper.sh: $MODEL done in $(( $(now) - T_ALL )) s wall; tables and figures in $OUT/report.md"
