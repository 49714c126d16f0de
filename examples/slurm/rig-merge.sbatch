#!/bin/bash
# The merge of a scenario's N shards into its report, once every shard has succeeded
# (submit.sh makes it depend on the array with afterok). Variables as rig-shard.sbatch's, and
#   RESULTS   the report folder to write, absolute (its JUnit file beside it, RESULTS.xml)
#SBATCH --job-name=rig-merge
set -euo pipefail
: "${RIG:?}" "${N:?}" "${SHARDS:?}" "${RESULTS:?}"
# The shards there: a missing one is named by the merge, with the shard to run again.
exec "$RIG" merge "$SHARDS"/* --out "$RESULTS" --junit "$RESULTS.xml"
