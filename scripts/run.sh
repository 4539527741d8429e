#!/bin/sh
# make run: the main job on the shipped defaults, in four short acts:
#   1. a look at the paper's model (gaitsim-info);
#   2. a 1 s muscle-driven simulation of it from the reference walk, written for OpenSim;
#   3. a few PPO updates of the gait task on planar18 (the small model), to show training;
#   4. the paper's experiment (scripts/reproduce_paper.sh --quick) with the seven shipped
#      controllers: flat, slippery and uneven ground, the tables, tests and figures.
set -e
OUT=${GAITSIM_RUN_DIR:-runs/make-run}
rm -rf "$OUT"
mkdir -p "$OUT"
echo "== 1. gaitsim-info models/fullbody92.osim"
build/gaitsim-info models/fullbody92.osim
echo
echo "== 2. gaitsim-sim: 1 s from the reference walk, every muscle at excitation 0.1, arms on stable PD"
build/gaitsim-sim models/fullbody92.osim --init data/walk_fullbody92.mot@0.2 --duration 1 --excitation 0.1 \
    --out "$OUT/sim.mot" --out-states "$OUT/sim_states.sto"
echo "wrote $OUT/sim.mot and $OUT/sim_states.sto (open them in OpenSim with models/fullbody92.osim)"
echo
echo "== 3. gaitsim-train: 3 PPO updates of the gait task on planar18 (16 envs x 50 steps)"
build/gaitsim-train --model models/planar18.osim --out "$OUT/train" --envs 16 --steps-per-env 50 \
    --updates 3 --hidden 64,64 --threads 2
echo
echo "== 4. the paper's experiment on planar18 with the seven shipped controllers (data/controllers/), short:"
echo "   4 flat trials, 4 slippery trials per friction, 2 uneven trials per height scale, 10 s each"
OUT="$OUT/study" sh scripts/reproduce_paper.sh --quick planar18
echo "The full experiment (20 / 100 / 10 trials of 20 s): scripts/reproduce_paper.sh; its committed"
echo "tables and figures are results/planar18/report.md, discussed in docs/results.md."
