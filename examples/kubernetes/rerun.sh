#!/bin/bash
# Writes the Job that runs some shards of shards.yaml again, for `kubectl create`:
#
#   examples/kubernetes/rerun.sh SHARDS [shards.yaml] | kubectl create -f - -o name
#
# SHARDS is a list such as 2,5-6: the form of the failed Job's status.failedIndexes (kubectl get
# job NAME -o jsonpath='{.status.failedIndexes}'). The Job is shards.yaml with a generated name
# (NAME-rerun-xxxxx, printed by kubectl), one completion per shard listed, and ONLY set, so that
# its pod i runs the i-th shard listed into the same folder as before.
set -euo pipefail
usage="usage: rerun.sh SHARDS [shards.yaml] (SHARDS as 2,5-6)"
[[ $# -ge 1 && $# -le 2 ]] || { echo "$usage" >&2; exit 2; }
only=$1
manifest=${2:-$(dirname "$0")/shards.yaml}
[[ -r $manifest ]] || { echo "rerun.sh: cannot read '$manifest'" >&2; exit 2; }
[[ $only =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] \
    || { echo "rerun.sh: '$only' is not a list of shards such as 2,5-6; $usage" >&2; exit 2; }
n=$(sed -n 's/^ *- { name: "N", value: "\([0-9]*\)" }$/\1/p' "$manifest")
[[ -n $n ]] || { echo "rerun.sh: $manifest sets no N (the line - { name: \"N\", value: \"16\" })" >&2; exit 2; }
count=0
IFS=, read -ra parts <<< "$only"
for part in "${parts[@]}"; do
    a=$((10#${part%-*})) b=$((10#${part#*-}))
    [[ $a -le $b ]] || { echo "rerun.sh: '$part' runs backwards" >&2; exit 2; }
    [[ $b -lt $n ]] || { echo "rerun.sh: shard $b is not one of 0 to $((n - 1)) (N = $n in $manifest)" >&2; exit 2; }
    count=$((count + b - a + 1))
done
# Each line to change must be there exactly once, as shards.yaml writes it; nothing is printed
# otherwise.
awk -v only="$only" -v count="$count" -v file="$manifest" '
    /^  name: /                      { sub(/name: /, "generateName: "); sub(/$/, "-rerun-"); n1++ }
    /^  completions: /               { sub(/[0-9]+.*/, count); n2++ }
    /^  parallelism: /               { sub(/[0-9]+.*/, count); n3++ }
    /^ *- { name: ONLY, value: "" }$/ { sub(/""/, "\"" only "\""); n4++ }
    { out = out $0 "\n" }
    END {
        if (n1 != 1 || n2 != 1 || n3 != 1 || n4 != 1) {
            print "rerun.sh: " file " is not shaped as shards.yaml (its metadata name, completions, parallelism and ONLY lines, once each)" > "/dev/stderr"
            exit 2
        }
        printf "%s", out
    }' "$manifest"
