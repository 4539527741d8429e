#!/bin/sh
# make run: the main job on the shipped defaults: a look at the paper's model, then a
# short muscle-driven simulation of it from the reference walk, written for OpenSim.
set -e
MODEL=models/fullbody92.osim
OUT=${GAITSIM_RUN_DIR:-runs/make-run}
mkdir -p "$OUT"
echo "== gaitsim-info $MODEL"
build/gaitsim-info "$MODEL"
echo
echo "== gaitsim-sim: 1 s from the reference walk, every muscle at excitation 0.1, arms held by stable PD"
build/gaitsim-sim "$MODEL" --init data/walk_fullbody92.mot@0.2 --duration 1 --excitation 0.1 \
    --out "$OUT/sim.mot" --out-states "$OUT/sim_states.sto"
echo "wrote $OUT/sim.mot and $OUT/sim_states.sto (open them in OpenSim with $MODEL)"
