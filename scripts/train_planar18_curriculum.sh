#!/bin/sh
# The planar18 standard controller in two stages (docs/training.md, "One hour on planar18"):
#   1. 1 s episodes (64 envs x 100 control steps) until the controller tracks the first
#      second of the walk;
#   2. from it, the paper's 2 s episodes (64 x 200), so that it learns to keep walking.
# Trained from scratch on 2 s episodes instead, the controller settles at r_track ~0.70.
# Usage: scripts/train_planar18_curriculum.sh [OUT_DIR]; environment: THREADS (2),
# STAGE1_UPDATES (700), STAGE2_UPDATES (2000), TRAIN (build/gaitsim-train). Either stage
# stops cleanly on SIGINT and continues with `gaitsim-train --resume OUT_DIR/stageN`.
set -e
OUT=${1:-runs/planar18_curriculum}
THREADS=${THREADS:-2}
TRAIN=${TRAIN:-build/gaitsim-train}
"$TRAIN" --model models/planar18.osim --out "$OUT/stage1" --envs 64 --steps-per-env 100 --hidden 256,128 \
    --lr 3e-4 --checkpoint-every 20 --threads "$THREADS" --seed 1 --updates "${STAGE1_UPDATES:-700}"
"$TRAIN" --model models/planar18.osim --out "$OUT/stage2" --init "$OUT/stage1/checkpoint.bin" --envs 64 \
    --steps-per-env 200 --lr 3e-4 --checkpoint-every 10 --threads "$THREADS" --seed 3 \
    --updates "${STAGE2_UPDATES:-2000}"
