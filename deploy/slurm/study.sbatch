#!/usr/bin/env bash
# One shard of a quadtune study per array task. Submit with submit.sh (the
# array, then the merge job after it), or by hand:
#   sbatch --array=0-2 deploy/slurm/study.sbatch
# Every task writes its own runs into $QUADTUNE_OUT/runs (a shared file
# system); `quadtune study --shard auto` reads SLURM_ARRAY_TASK_ID,
# SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT. A task that is re-run
# rewrites only its own run files; the merge refuses runs of another config.
#SBATCH --job-name=quadtune-study
#SBATCH --array=0-2
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=quadtune-study-%A_%a.out
set -euo pipefail
: "${QUADTUNE:=quadtune}"                 # the binary (cargo build --release: target/release/quadtune)
: "${QUADTUNE_CONFIG:?set QUADTUNE_CONFIG to the study config file (the same for every task and the merge)}"
: "${QUADTUNE_OUT:?set QUADTUNE_OUT to a directory on the shared file system}"
exec "$QUADTUNE" study --config "$QUADTUNE_CONFIG" --out "$QUADTUNE_OUT" \
  --device "${QUADTUNE_DEVICE:-auto}" --threads "${SLURM_CPUS_PER_TASK:-0}" --shard auto
