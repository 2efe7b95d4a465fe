#!/usr/bin/env bash
# tools/cluster/sweep-slurm.sbatch on a real Slurm: a 3-task array job of a 6-point sweep, merged by
# a Slurm job that depends on the array (the sbatch file's recipe), must give the same sweep.csv,
# byte for byte, as one unsharded `tacit sweep`; and an array whose task 2 fails must be seen to
# fail (sbatch --wait's exit code, the missing shard, the merge job cancelled).
#
#   tools/cluster/slurm-local.sh start && tests/cluster/test_slurm.sh; tools/cluster/slurm-local.sh stop
#
# $TACIT is the binary (default target/release/tacit); $SLURM_CONF defaults to slurm-local.sh's.
# Exit 0: every check passed; 1: a check failed (what and why on stderr, with the tasks' logs).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
tacit=${TACIT:-$root/target/release/tacit}
export SLURM_CONF=${SLURM_CONF:-/var/lib/tacit-slurm/slurm.conf}
# Seconds any one sbatch --wait may take before the test gives up (and cancels the job).
limit=${TACIT_SLURM_JOB_TIMEOUT:-120}

fail() {
    echo "test_slurm: FAIL: $*" >&2
    local f
    for f in "$work"/*.log; do
        [ -f "$f" ] || continue
        echo "--- $f" >&2
        tail -n 20 "$f" >&2
    done
    exit 1
}

[ -x "$tacit" ] || { echo "test_slurm: no tacit binary at $tacit (cargo build --release -p tacit-sim)" >&2; exit 1; }
sinfo -h >/dev/null 2>&1 || {
    echo "test_slurm: no Slurm answers (SLURM_CONF=$SLURM_CONF): run tools/cluster/slurm-local.sh start" >&2
    exit 1
}
work=$(mktemp -d /tmp/tacit-slurm-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
# shellcheck disable=SC2054 # 0.5,1 is one value: a list of two grid points
study=("$root/scenarios/mobile/a1-follower-manoeuvres-1khz.toml"
    --param follower.k_f_mps=0.1..0.5:3 --param follower.rho_f_inf_n=0.5,1)

# sbatch --parsable --wait "$@" under a time limit; the job id goes to $work/$name.jid, the exit
# code to $rc. A job still running at the limit is cancelled and the test fails.
submit() {
    local name=$1
    shift
    rc=0
    timeout "$limit" sbatch --parsable --wait --output="$work/$name-%A_%a.log" "$@" >"$work/$name.jid" || rc=$?
    if [ "$rc" = 124 ]; then
        scancel "$(cut -d';' -f1 "$work/$name.jid")" 2>/dev/null || true
        fail "$name: the job did not finish within $limit s (cancelled)"
    fi
    jid=$(cut -d';' -f1 "$work/$name.jid")
    [[ $jid =~ ^[0-9]+$ ]] || fail "$name: sbatch printed no job id (exit $rc)"
}

# The study run directly, unsharded.
"$tacit" sweep "${study[@]}" --out "$work/whole" >"$work/whole.log" 2>&1 || fail "the unsharded sweep failed"

# 1. The array, one shard per task, then the merge as a job depending on it.
submit array --array=1-3 --cpus-per-task=1 --export="ALL,TACIT=$tacit,OUT=$work/out" \
    "$root/tools/cluster/sweep-slurm.sbatch" "${study[@]}"
[ "$rc" = 0 ] || fail "array job $jid: sbatch --wait exited $rc"
for i in 1 2 3; do
    for ext in csv json; do
        [ -s "$work/out/sweep-$i-of-3.$ext" ] || fail "array job $jid: task $i wrote no sweep-$i-of-3.$ext"
    done
done
submit merge --dependency="afterok:$jid" --cpus-per-task=1 \
    --wrap="'$tacit' sweep-merge '$work'/out/sweep-*-of-3.csv"
[ "$rc" = 0 ] || fail "merge job $jid: sbatch --wait exited $rc"
compgen -G "$work/merge-*.log" >/dev/null || fail "merge job $jid left no log: it did not run"
[ -s "$work/out/sweep.csv" ] || fail "merge job $jid wrote no sweep.csv"
if ! diff -u "$work/whole/sweep.csv" "$work/out/sweep.csv" >"$work/diff.log"; then
    fail "the merged sweep.csv differs from the unsharded one (diff.log)"
fi
echo "test_slurm: array of 3 + merge job = the unsharded sweep ($(($(wc -l <"$work/out/sweep.csv") - 1)) rows)"

# 2. Task 2 of the array fails: sbatch --wait must say so, its shard must be missing (the others
#    written), and the merge job depending on it must be cancelled without writing sweep.csv.
cat >"$work/failing-tacit" <<EOF
#!/bin/sh
if [ "\$SLURM_ARRAY_TASK_ID" = 2 ]; then echo "task 2 fails on purpose" >&2; exit 3; fi
exec '$tacit' "\$@"
EOF
chmod +x "$work/failing-tacit"
submit failing --array=1-3 --cpus-per-task=1 --export="ALL,TACIT=$work/failing-tacit,OUT=$work/bad" \
    "$root/tools/cluster/sweep-slurm.sbatch" "${study[@]}"
[ "$rc" != 0 ] || fail "array job $jid with a failing task: sbatch --wait exited 0"
[ ! -e "$work/bad/sweep-2-of-3.csv" ] || fail "the failing task 2 wrote a shard"
if [ ! -s "$work/bad/sweep-1-of-3.csv" ] || [ ! -s "$work/bad/sweep-3-of-3.csv" ]; then
    fail "tasks 1 and 3 of array job $jid did not both write their shard"
fi
failing=$jid failing_rc=$rc
submit badmerge --dependency="afterok:$failing" --cpus-per-task=1 \
    --wrap="'$tacit' sweep-merge '$work'/bad/sweep-*-of-3.csv"
# Slurm opens a job's --output file when the job starts: none means it never ran.
if compgen -G "$work/badmerge-*.log" >/dev/null || [ -e "$work/bad/sweep.csv" ]; then
    fail "merge job $jid ran although task 2 of $failing failed"
fi
echo "test_slurm: a failing task fails the array (sbatch --wait exited $failing_rc) and cancels the merge"
echo "test_slurm: ok"
