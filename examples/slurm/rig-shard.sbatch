#!/bin/bash
# One shard of a rig scenario: array task K runs `rig scenario --shard K/N`. Submitted by
# submit.sh (or rerun.sh), which passes its resources as sbatch options and these variables:
#   RIG       the rig binary, an absolute path every node reaches (the merge refuses shards of
#             another build)
#   SCENARIO  the scenario file, absolute
#   N         the number of shards
#   SHARDS    the folder of this scenario's shards for this N, absolute
#SBATCH --job-name=rig-shard
set -euo pipefail
: "${RIG:?}" "${SCENARIO:?}" "${N:?}" "${SHARDS:?}" "${SLURM_ARRAY_TASK_ID:?}"
exec "$RIG" scenario "$SCENARIO" \
    --shard "$SLURM_ARRAY_TASK_ID/$N" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$SHARDS/$SLURM_ARRAY_TASK_ID"
