#!/usr/bin/env bash
# One `tacit sweep` as N shards run side by side on this machine with GNU parallel, then merged.
#
#   tools/cluster/sweep-parallel.sh N OUT SCENARIO --param KEY=a..b:n [--param ...]
#
# e.g. tools/cluster/sweep-parallel.sh 4 out/sweep-k_f scenarios/mobile/a1-follower-manoeuvres.toml \
#          --param follower.k_f_mps=0.1..1:8 --param sim.control_rate_hz=1000..20000:4:log
#
# Each shard is a process of its own (each also runs its points in parallel threads; RAYON_NUM_THREADS
# caps them). $TACIT names the binary (default: tacit on the PATH). The merged sweep.csv is the same
# as one unsharded `tacit sweep` of the same study.
set -euo pipefail
if [ $# -lt 3 ]; then
    sed -n '2,12p' "$0" >&2
    exit 2
fi
n=$1 out=$2
shift 2
tacit=${TACIT:-tacit}
command -v parallel >/dev/null || { echo "GNU parallel is not installed (apt-get install parallel)" >&2; exit 1; }
mkdir -p "$out"
# --halt now,fail=1: one failed shard stops the rest, and the script fails.
parallel --will-cite --halt now,fail=1 -j "${JOBS:-$n}" \
    "$tacit" sweep "$@" --shard {}/"$n" --out "$out" ::: $(seq 1 "$n")
"$tacit" sweep-merge "$out"/sweep-*-of-"$n".csv --out "$out"
