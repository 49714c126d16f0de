#!/bin/bash
# Finishes a submission whose shards failed, from any directory:
#
#   examples/slurm/rerun.sh [--cpus C] [--mem M] [--time T] shards/NAME/N<N>.env [K ...]
#
# Runs the shards K ... again, or without K the shards whose folders are missing, and a new merge
# that waits for them; the other shards' outputs are already in place. After a shard fails, the
# merge job waits for ever (afterok can no longer be met: Slurm shows it PENDING with
# Reason=DependencyNeverSatisfied, and requeueing the shard does not release it): this cancels
# it. With every shard there and none named, it submits the merge alone (after a merge that
# failed or ran out of time). The jobs get the submission's resources, or those given (more
# --time after a TIMEOUT). Refuses while the array has tasks queued or running, or while the
# merge runs or waits for anything but a failed shard. Prints the job ids and records them in
# the .env file.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage="usage: rerun.sh [--cpus C] [--mem M] [--time T] shards/NAME/N<N>.env [K ...]"
# shellcheck source-path=SCRIPTDIR source=jobs.sh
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
if [[ -n $(squeue -h -j "$ARRAY" -o %i 2>/dev/null) ]]; then
    echo "rerun.sh: array job $ARRAY still has shards queued or running (squeue -j $ARRAY): wait for them, or cancel them (scancel $ARRAY $MERGE)" >&2
    exit 2
fi
read -r merge_state merge_reason < <(squeue -h -j "$MERGE" -o "%T %r" 2>/dev/null; echo) || true
stuck=''
case $merge_state in
    '') ;;
    PENDING)
        [[ $merge_reason == DependencyNeverSatisfied ]] || {
            echo "rerun.sh: merge job $MERGE waits to run ($merge_reason): its shards all succeeded" >&2
            exit 2
        }
        stuck=$MERGE ;;
    *) echo "rerun.sh: merge job $MERGE is $merge_state: its shards all succeeded" >&2; exit 2 ;;
esac
if [[ ${#todo[@]} -eq 0 ]]; then
    for ((k = 0; k < N; k++)); do [[ -d $SHARDS/$k ]] || todo+=("$k"); done
fi
[[ -z $stuck ]] || scancel "$stuck"
note=${stuck:+ (merge job $stuck, stuck, cancelled)}
if [[ ${#todo[@]} -eq 0 ]]; then
    submit_merge
    write_env "$env_file"
    echo "merge job $MERGE: merges the $N shards in $SHARDS again, into $RESULTS$note"
    exit 0
fi
tasks=$(IFS=,; echo "${todo[*]}")
submit_jobs "$tasks"
write_env "$env_file"
echo "array job $ARRAY: shards $tasks of $(basename "$SCENARIO" .toml) again"
echo "merge job $MERGE: runs when they have succeeded, into $RESULTS$note"
