# shellcheck shell=bash
# shellcheck disable=SC2034,SC2154 # variables set for and by the scripts that source this file
# Sourced by submit.sh and rerun.sh; $usage is the sourcing script's usage line.
#
# parse_options ALLOWED ARG...: the options in ALLOWED (of --shards N, --cpus C, --mem M,
#   --time T, anywhere among the arguments) into OPT_N, OPT_CPUS, OPT_MEM, OPT_TIME (empty where
#   not given); the other arguments into ARGS.
# submit_jobs TASKS: submits the shard array tasks TASKS (an sbatch --array list: 0-15, or 2,5)
#   and the merge that waits for them, with the submission's variables (DIR, RIG, SCENARIO, N,
#   SHARDS, RESULTS, LOGS, CPUS, MEM, TIME) set; sets ARRAY and MERGE to the two job ids.
#   submit_array TASKS and submit_merge [SBATCH OPTION...] are its two halves.
# write_env FILE: records those variables and the job ids in FILE, for rerun.sh.
parse_options() {
    local allowed=$1 me
    me=$(basename "$0")
    shift
    OPT_N='' OPT_CPUS='' OPT_MEM='' OPT_TIME='' ARGS=()
    while [[ $# -gt 0 ]]; do
        case $1 in
            --shards | --cpus | --mem | --time)
                [[ " $allowed " == *" $1 "* ]] || { echo "$me: $1 is not an option here; $usage" >&2; exit 2; }
                [[ $# -ge 2 && -n $2 ]] || { echo "$me: $1 needs a value; $usage" >&2; exit 2; }
                case $1 in
                    --shards) OPT_N=$2 ;;
                    --cpus) OPT_CPUS=$2 ;;
                    --mem) OPT_MEM=$2 ;;
                    --time) OPT_TIME=$2 ;;
                esac
                shift 2
                ;;
            -*) echo "$me: unknown option '$1'; $usage" >&2; exit 2 ;;
            *) ARGS+=("$1"); shift ;;
        esac
    done
    [[ -z $OPT_N || $OPT_N =~ ^[1-9][0-9]*$ ]] || { echo "$me: --shards must be a whole number from 1 (got '$OPT_N')" >&2; exit 2; }
    [[ -z $OPT_CPUS || $OPT_CPUS =~ ^[1-9][0-9]*$ ]] || { echo "$me: --cpus must be a whole number from 1 (got '$OPT_CPUS')" >&2; exit 2; }
}

submit_jobs() {
    submit_array "$1"
    submit_merge --dependency=afterok:"$ARRAY"
}

# The folder of these scripts, for the sbatch files beside them.
JOBS_HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

# sbatch_job SCRIPT PER_TASK LOG [SBATCH OPTION...]: submits SCRIPT (beside these scripts) with
# PER_TASK CPUs, the submission's memory and time, its variables exported, in DIR, its log
# LOGS/LOG; prints its id. Slurm opens the log before the job starts, and a missing folder fails
# the job with exit 0:53 and no log at all, so the folder is made first.
sbatch_job() {
    local script=$1 per_task=$2 log=$3 id
    shift 3
    export RIG SCENARIO N SHARDS RESULTS
    mkdir -p "$LOGS"
    id=$(sbatch --parsable "$@" --chdir="$DIR" \
        --cpus-per-task="$per_task" ${MEM:+--mem="$MEM"} --time="$TIME" \
        --output="$LOGS/$log" --export=ALL "$JOBS_HERE/$script")
    # --parsable prints "id" or "id;cluster": the id is the part before any ';'.
    echo "${id%%;*}"
}

submit_array() {
    local name
    name=$(basename "$SCENARIO" .toml)
    ARRAY=$(sbatch_job rig-shard.sbatch "$CPUS" "rig-shard-$name-N$N-%A_%a.log" --array="$1")
}

submit_merge() {
    local name
    name=$(basename "$SCENARIO" .toml)
    MERGE=$(sbatch_job rig-merge.sbatch 1 "rig-merge-$name-N$N-%j.log" "$@")
}

write_env() {
    # Written beside and renamed into place: a stop leaves the old file or the new one.
    printf '%s=%q\n' DIR "$DIR" RIG "$RIG" SCENARIO "$SCENARIO" N "$N" SHARDS "$SHARDS" \
        RESULTS "$RESULTS" LOGS "$LOGS" CPUS "$CPUS" MEM "$MEM" TIME "$TIME" \
        ARRAY "$ARRAY" MERGE "$MERGE" > "$1.new"
    mv "$1.new" "$1"
}
