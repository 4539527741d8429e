#!/bin/sh
# make run: the main job on the shipped defaults. Today: a look at the paper's model.
set -e
MODEL=models/fullbody92.osim
[ -f "$MODEL" ] || MODEL=models/opensim/gait2392_thelen2003muscle.osim
echo "== gaitsim-info $MODEL"
build/gaitsim-info "$MODEL"
