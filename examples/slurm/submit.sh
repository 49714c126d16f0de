#!/bin/bash
# Submits a rig scenario to Slurm as a job array of N shards and a merge that waits for them all:
#
#   examples/slurm/submit.sh [--shards N] [--cpus C] [--mem M] [--time T] SCENARIO.toml
#
# from the directory that is to hold shards/, results/ and logs/ (on a file system every node
# sees). Defaults: N = 16, one CPU per shard (rig scenario --threads follows it), the cluster's
# default memory, 02:00:00; or the variables RIG_SHARDS, RIG_CPUS, RIG_MEM, RIG_TIME. The merge
# asks for one CPU. The rig binary is the one on this shell's PATH (or $RIG), by its absolute
# path: every node must reach the same file there. Each scenario and N has a folder of its own,
# shards/NAME/N<N>/ (NAME the file's name without .toml); its parameters and job ids are kept
# beside it (shards/NAME/N<N>.env) for rerun.sh. The report is results/NAME/, whatever N.
# Prints both job ids.
# shellcheck source-path=SCRIPTDIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage="usage: submit.sh [--shards N] [--cpus C] [--mem M] [--time T] SCENARIO.toml"
# shellcheck source=jobs.sh
source "$here/jobs.sh"
N=${RIG_SHARDS:-16} CPUS=${RIG_CPUS:-1} MEM=${RIG_MEM:-} TIME=${RIG_TIME:-02:00:00}
parse_options "--shards --cpus --mem --time" "$@"
N=${OPT_N:-$N} CPUS=${OPT_CPUS:-$CPUS} MEM=${OPT_MEM:-$MEM} TIME=${OPT_TIME:-$TIME}
[[ ${#ARGS[@]} -eq 1 ]] || { echo "$usage" >&2; exit 2; }
[[ $N =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: RIG_SHARDS must be a whole number from 1 (got '$N')" >&2; exit 2; }
[[ $CPUS =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: RIG_CPUS must be a whole number from 1 (got '$CPUS')" >&2; exit 2; }
# A bare name not here is looked up in scenarios/, as rig scenario does.
arg=${ARGS[0]}
[[ -e $arg || $arg == */* || ! -e scenarios/$arg ]] || arg=scenarios/$arg
SCENARIO=$(realpath -e "$arg" 2>/dev/null) || { echo "submit.sh: cannot read the scenario '${ARGS[0]}'" >&2; exit 2; }
RIG=$(command -v "${RIG:-rig}") || { echo "submit.sh: no rig on PATH (or set RIG=/path/to/rig)" >&2; exit 2; }
RIG=$(realpath "$RIG")
name=$(basename "$SCENARIO" .toml)
DIR=$PWD
SHARDS=$PWD/shards/$name/N$N
RESULTS=$PWD/results/$name
LOGS=$PWD/logs
mkdir -p "$SHARDS" "$(dirname "$RESULTS")"
submit_jobs "0-$((N - 1))"
write_env "$SHARDS.env"
echo "array job $ARRAY: $N shards of $name into $SHARDS"
echo "merge job $MERGE: runs when every shard has succeeded, into $RESULTS"
