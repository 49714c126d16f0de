#!/bin/bash
# Submits a rig scenario to Slurm as a job array of N shards and a merge that waits for them all:
#
#   examples/slurm/submit.sh [--shards N] [--cpus C] [--mem M] [--time T] SCENARIO.toml
#
# from the directory that is to hold shards/, results/ and logs/ (on a file system every node
# sees). Defaults: N = 16, one CPU per shard (rig scenario --threads follows it), the cluster's
# default memory, 02:00:00;
# or the variables RIG_SHARDS, RIG_CPUS, RIG_MEM, RIG_TIME. The merge asks for one CPU. The rig
# binary is the one on this shell's PATH (or $RIG), by its absolute path: every node must reach
# the same file there. Each scenario and N has a folder of its own, shards/NAME/N<N>/; its
# parameters and job ids are kept beside it (shards/NAME/N<N>.env) for rerun.sh. Prints both
# job ids.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
N=${RIG_SHARDS:-16} CPUS=${RIG_CPUS:-1} MEM=${RIG_MEM:-} TIME=${RIG_TIME:-02:00:00}
usage="usage: submit.sh [--shards N] [--cpus C] [--mem M] [--time T] SCENARIO.toml"
while [[ $# -gt 1 ]]; do
    case $1 in
        --shards) N=$2 ;;
        --cpus) CPUS=$2 ;;
        --mem) MEM=$2 ;;
        --time) TIME=$2 ;;
        *) echo "submit.sh: unknown option '$1'; $usage" >&2; exit 2 ;;
    esac
    shift 2
done
[[ $# -eq 1 ]] || { echo "$usage" >&2; exit 2; }
[[ $N =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: --shards must be a whole number from 1 (got '$N')" >&2; exit 2; }
SCENARIO=$(realpath -e "$1") || { echo "submit.sh: cannot read the scenario '$1'" >&2; exit 2; }
RIG=$(command -v "${RIG:-rig}") || { echo "submit.sh: no rig on PATH (or set RIG=/path/to/rig)" >&2; exit 2; }
RIG=$(realpath "$RIG")
name=$(basename "$SCENARIO" .toml)
SHARDS=$PWD/shards/$name/N$N
RESULTS=$PWD/results/$name
LOGS=$PWD/logs
mkdir -p "$LOGS" "$SHARDS" "$(dirname "$RESULTS")"
DIR=$PWD
# shellcheck source=jobs.sh
source "$here/jobs.sh"
submit_jobs "0-$((N - 1))"
cat > "$SHARDS.env" <<ENV
DIR='$PWD'
RIG='$RIG'
SCENARIO='$SCENARIO'
N=$N
SHARDS='$SHARDS'
RESULTS='$RESULTS'
LOGS='$LOGS'
CPUS=$CPUS
MEM='$MEM'
TIME=$TIME
ARRAY=$ARRAY
MERGE=$MERGE
ENV
echo "array job $ARRAY: $N shards of $name into $SHARDS"
echo "merge job $MERGE: runs when every shard has succeeded, into $RESULTS"
