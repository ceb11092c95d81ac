#!/usr/bin/env bash
# The merge after the array (submit.sh adds --dependency=afterok:<array job>):
# study.json, study.md and the figure, byte-identical to an unsharded study.
#SBATCH --job-name=quadtune-study-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=quadtune-study-merge-%j.out
set -euo pipefail
: "${QUADTUNE:=quadtune}"
: "${QUADTUNE_CONFIG:?set QUADTUNE_CONFIG}"
: "${QUADTUNE_OUT:?set QUADTUNE_OUT}"
exec "$QUADTUNE" study --config "$QUADTUNE_CONFIG" --out "$QUADTUNE_OUT" --merge "$QUADTUNE_OUT"
