#!/usr/bin/env bash
# One `tacit sweep` as a Slurm job array: each array task runs one shard (`--shard env` reads
# SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT), and a job that waits for them all merges them.
#
#   jid=$(sbatch --parsable --array=1-16 tools/cluster/sweep-slurm.sbatch SCENARIO --param ... )
#   sbatch --dependency=afterok:$jid --wrap "tacit sweep-merge ${OUT:-out/sweep-slurm}/sweep-*-of-16.csv"
#
# The array's size is the shard count: change --array above and the merge's "of-16" together.
# $OUT (default out/sweep-slurm) must be on a file system every node sees; $TACIT names the binary
# (default: tacit on the PATH). Options given to sbatch override the #SBATCH lines below, e.g.
# --cpus-per-task=1 on a node with fewer than 4 CPUs. If a task fails, the merge's afterok can never
# be met: Slurm cancels it under DependencyParameters=kill_invalid_depend, else it stays pending
# (scancel it). tests/cluster/test_slurm.sh runs all this on a one-node Slurm (docs/cluster.md).
#SBATCH --job-name=tacit-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=tacit-sweep-%A_%a.log
set -euo pipefail
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "${TACIT:-tacit}" sweep "$@" --shard env --out "${OUT:-out/sweep-slurm}"
