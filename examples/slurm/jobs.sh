# Sourced by submit.sh and rerun.sh: submits shard array tasks and the merge that waits for them,
# with the submission's variables (DIR, RIG, SCENARIO, N, SHARDS, RESULTS, LOGS, CPUS, MEM, TIME)
# set. `submit_jobs TASKS` (an sbatch --array list: 0-15, or 2,5) sets ARRAY and MERGE to the two
# job ids.
submit_jobs() {
    local here name
    here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
    name=$(basename "$SCENARIO" .toml)
    export RIG SCENARIO N SHARDS RESULTS
    # --parsable prints "id" or "id;cluster": the id is the part before any ';'.
    ARRAY=$(sbatch --parsable --array="$1" --chdir="$DIR" \
        --cpus-per-task="$CPUS" ${MEM:+--mem="$MEM"} --time="$TIME" \
        --output="$LOGS/rig-shard-${name}-N${N}-%A_%a.log" --export=ALL \
        "$here/rig-shard.sbatch")
    ARRAY=${ARRAY%%;*}
    MERGE=$(sbatch --parsable --dependency=afterok:"$ARRAY" --chdir="$DIR" \
        --cpus-per-task=1 ${MEM:+--mem="$MEM"} --time="$TIME" \
        --output="$LOGS/rig-merge-${name}-N${N}-%j.log" --export=ALL \
        "$here/rig-merge.sbatch")
    MERGE=${MERGE%%;*}
}
