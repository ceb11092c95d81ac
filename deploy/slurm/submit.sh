#!/usr/bin/env bash
# Submits a sharded study: an array of N tasks, then the merge once every
# task has succeeded.  Usage: deploy/slurm/submit.sh CONFIG OUT [N]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
export QUADTUNE_CONFIG="$(realpath "$1")" QUADTUNE_OUT="$(realpath -m "$2")"
n="${3:-3}"
mkdir -p "$QUADTUNE_OUT"
array=$(sbatch --parsable --export=ALL --array="0-$((n - 1))" "$here/study.sbatch")
merge=$(sbatch --parsable --export=ALL --dependency="afterok:${array%%;*}" "$here/merge.sbatch")
echo "array job $array, merge job $merge: $QUADTUNE_OUT/study.json when both are done"
