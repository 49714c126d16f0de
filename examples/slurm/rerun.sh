#!/bin/bash
# Runs failed shards of a submission again and submits its merge again, from any directory:
#
#   examples/slurm/rerun.sh [--cpus C] [--mem M] [--time T] shards/NAME/N<N>.env [K ...]
#
# Without K, the shards whose folders are missing, once the array has no task queued or running.
# After a shard fails, the merge job waits for ever (afterok can no longer be met: Slurm shows it
# PENDING with Reason=DependencyNeverSatisfied, and requeueing the shard does not release it).
# This cancels that merge job, submits the shards again with the submission's resources (or
# those given: more --time after a TIMEOUT), and a new merge that waits for them; the other
# shards' outputs are already in place. Prints both job ids and records them in the .env file.
# shellcheck source-path=SCRIPTDIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage="usage: rerun.sh [--cpus C] [--mem M] [--time T] shards/NAME/N<N>.env [K ...]"
# shellcheck source=jobs.sh
source "$here/jobs.sh"
parse_options "--cpus --mem --time" "$@"
[[ ${#ARGS[@]} -ge 1 ]] || { echo "$usage" >&2; exit 2; }
env_file=$(realpath -e "${ARGS[0]}" 2>/dev/null) || { echo "rerun.sh: cannot read '${ARGS[0]}'; $usage" >&2; exit 2; }
# shellcheck disable=SC1090
source "$env_file"
CPUS=${OPT_CPUS:-$CPUS} MEM=${OPT_MEM:-$MEM} TIME=${OPT_TIME:-$TIME}
todo=("${ARGS[@]:1}")
for k in "${todo[@]}"; do
    [[ $k =~ ^[0-9]+$ && $k -lt $N ]] || { echo "rerun.sh: shard '$k' is not one of 0 to $((N - 1))" >&2; exit 2; }
done
if [[ ${#todo[@]} -eq 0 ]]; then
    if [[ -n $(squeue -h -j "$ARRAY" -o %i 2>/dev/null) ]]; then
        echo "rerun.sh: array job $ARRAY still has shards queued or running (squeue -j $ARRAY): wait for them, or name the shards to run again" >&2
        exit 2
    fi
    for ((k = 0; k < N; k++)); do [[ -d $SHARDS/$k ]] || todo+=("$k"); done
    [[ ${#todo[@]} -gt 0 ]] || { echo "rerun.sh: all $N shards are in $SHARDS; name the shards to run again" >&2; exit 2; }
fi
merge_state=$(squeue -h -j "$MERGE" -o %T 2>/dev/null || true)
[[ $merge_state != RUNNING ]] || { echo "rerun.sh: merge job $MERGE is running: its shards are all there" >&2; exit 2; }
note=''
if [[ $merge_state == PENDING ]]; then
    scancel "$MERGE"
    note=" (merge job $MERGE, stuck, cancelled)"
fi
tasks=$(IFS=,; echo "${todo[*]}")
submit_jobs "$tasks"
write_env "$env_file"
echo "array job $ARRAY: shards $tasks of $(basename "$SCENARIO" .toml) again"
echo "merge job $MERGE: runs when they have succeeded, into $RESULTS$note"
