#!/bin/sh
# The same training run (make bench; docs/cluster.md) in one process with 1 and 2 threads
# and as 2 MPI ranks x 1 thread over shared memory and over TCP: samples/s (median over
# the updates after the first, from progress.csv), the CPU time of the whole job per
# sample (user + sys of every process, model loading included), and the check that every layout wrote
# the same checkpoint; then the bytes and wall time of an update's two exchanges at the
# paper's scale (build/bench/bench_dist). Usage: scripts/bench_mpi.sh [MODEL [ENVS STEPS UPDATES]]
model=${1:-models/planar18.osim}
envs=${2:-8}; steps=${3:-200}; updates=${4:-4}
tmp=$(mktemp -d /tmp/gs_bench_mpi_XXXXXX) || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
mpirun="mpirun --oversubscribe -np 2"
run="build/gaitsim-train --model $model --envs $envs --steps-per-env $steps --updates $updates --checkpoint-every 1000000"

median_rate() { # samples/s of updates 2.. of progress.csv
    tail -n +3 "$1/progress.csv" | cut -d, -f3 | sort -g | awk '{v[NR] = $1} END {
        if (NR == 0) print "?"; else if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}

echo "training $model, $envs envs x $steps steps, $updates updates (samples/s: median of updates 2..$updates)"
status=0
for layout in "1x1" "1x2" "2x1 shm" "2x1 tcp"; do
    case $layout in
        1x1) cmd="$run --threads 1" ;;
        1x2) cmd="$run --threads 2" ;;
        "2x1 shm") cmd="$mpirun --mca btl self,vader $run --threads 1" ;;
        "2x1 tcp") cmd="$mpirun --mca btl self,tcp $run --threads 1" ;;
    esac
    dir="$tmp/$(echo "$layout" | tr ' ' _)"
    if ! /usr/bin/time -f "%e %U %S" -o "$dir.time" $cmd --out "$dir" > "$dir.log" 2>&1; then
        echo "  $layout: failed (see $dir.log)"; status=1; continue
    fi
    same="same checkpoint"
    cmp -s "$dir/checkpoint.bin" "$tmp/1x1/checkpoint.bin" || { same="OTHER CHECKPOINT"; status=1; }
    read -r wall user sys < "$dir.time"
    printf '  %-8s %8.0f samples/s  %6.1f s wall  %6.2f CPU ms/sample  %s\n' "$layout" "$(median_rate "$dir")" \
        "$wall" "$(echo "1000 * ($user + $sys) / ($envs * $steps * $updates)" | bc -l)" "$same"
done
for btl in self,vader self,tcp; do
    echo "the exchanges of one update at the paper's scale, 2 ranks, --mca btl $btl:"
    $mpirun --mca btl $btl build/bench/bench_dist | tail -n +2 || status=1
done
[ $status -eq 0 ] && rm -rf "$tmp"
exit $status
