#!/bin/bash
# Re-runs failed shards of a submission and submits its merge again:
#
#   examples/slurm/rerun.sh shards/NAME/N<N>.env K [K ...]
#
# After a shard fails, the merge job waits for ever (afterok can no longer be met; Slurm shows
# it PENDING with Reason=DependencyNeverSatisfied, and requeueing the shard does not release it).
# This cancels that merge job, submits the shards K ... again with the submission's resources,
# and a new merge that waits for them (the other shards' outputs are already in place). Prints
# both job ids and records the new merge in the .env file.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage="usage: rerun.sh shards/NAME/N<N>.env K [K ...]"
[[ $# -ge 2 ]] || { echo "$usage" >&2; exit 2; }
env_file=$(realpath -e "$1") || { echo "rerun.sh: cannot read '$1'; $usage" >&2; exit 2; }
shift
# shellcheck disable=SC1090
source "$env_file"
for k in "$@"; do
    [[ $k =~ ^[0-9]+$ && $k -lt $N ]] || { echo "rerun.sh: shard '$k' is not one of 0 to $((N - 1))" >&2; exit 2; }
done
scancel "$MERGE" 2>/dev/null || true
export RIG SCENARIO N SHARDS RESULTS
name=$(basename "$SCENARIO" .toml)
tasks=$(IFS=,; echo "$*")
array=$(sbatch --parsable --array="$tasks" --chdir="$DIR" \
    --cpus-per-task="$CPUS" ${MEM:+--mem="$MEM"} --time="$TIME" \
    --output="$LOGS/rig-shard-${name}-N${N}-%A_%a.log" --export=ALL \
    "$here/rig-shard.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterok:"$array" --chdir="$DIR" \
    --cpus-per-task=1 ${MEM:+--mem="$MEM"} --time="$TIME" \
    --output="$LOGS/rig-merge-${name}-N${N}-%j.log" --export=ALL \
    "$here/rig-merge.sbatch")
merge=${merge%%;*}
sed -i "s/^MERGE=.*/MERGE=$merge/" "$env_file"
echo "array job $array: shards $tasks of $name again"
echo "merge job $merge: runs when they have succeeded, into $RESULTS (merge job $MERGE cancelled)"
