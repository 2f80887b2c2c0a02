#!/usr/bin/env bash
# The references of a split bench (found in --reference-dir, or rendered and cached in
# OUT/cache/), beside the cells.
#SBATCH --job-name=mlt-bench-refs
#SBATCH --output=%x-%j.log
set -euo pipefail
: "${MLT:?}" "${MLT_BENCH_ARGS:?}"
read -r -a args <<< "$MLT_BENCH_ARGS"
exec "$MLT" bench "${args[@]}" --threads "${SLURM_CPUS_PER_TASK:-0}" --no-progress \
    --references-only
