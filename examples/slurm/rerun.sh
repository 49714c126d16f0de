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
stuck=$MERGE
scancel "$stuck" 2>/dev/null || true
tasks=$(IFS=,; echo "$*")
# shellcheck source=jobs.sh
source "$here/jobs.sh"
submit_jobs "$tasks"
sed -i "s/^MERGE=.*/MERGE=$MERGE/" "$env_file"
echo "array job $ARRAY: shards $tasks of $(basename "$SCENARIO" .toml) again"
echo "merge job $MERGE: runs when they have succeeded, into $RESULTS (merge job $stuck cancelled)"
