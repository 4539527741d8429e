#!/bin/sh
# make run: the main job on the shipped defaults, in four short acts:
#   1. a look at the paper's model (gaitsim-info);
#   2. a 1 s muscle-driven simulation of it from the reference walk, written for OpenSim;
#   3. a few PPO updates of the gait task on planar18 (the small model), to show training;
#   4. the shipped controllers (data/controllers/) walking onto slippery ground: the paper's
#      survival table with its statistics, summary.json, trials.csv and figures.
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
set -- data/controllers/planar18_*.ckpt
if [ -f "$1" ]; then
    POLICIES=""
    for c in "$@"; do
        name=$(basename "$c" .ckpt | sed 's/^planar18_//')
        POLICIES="$POLICIES --policy $name=$c"
    done
    echo "== 4. gaitsim-eval: the shipped controllers on slippery ground (5 m at mu 0.8, then 0.20-0.40)"
    build/gaitsim-eval --model models/planar18.osim $POLICIES --scenario slippery --trials 4 --duration 10 \
        --threads 2 --seed 1 --out "$OUT/eval"
    echo "wrote $OUT/eval/summary.json, trials.csv and the figures (*.svg)"
fi
