#!/usr/bin/env bash
# One cell of a split bench (one scene, mode and seed): array task I runs cell I into
# OUT/cells/I/. Submitted by scripts/slurm/submit-bench (MLT, MLT_BENCH_ARGS set there).
#SBATCH --job-name=mlt-bench-cell
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
: "${MLT:?}" "${MLT_BENCH_ARGS:?}" "${SLURM_ARRAY_TASK_ID:?}"
read -r -a args <<< "$MLT_BENCH_ARGS"
exec "$MLT" bench "${args[@]}" --threads "${SLURM_CPUS_PER_TASK:-0}" --no-progress \
    --cell "$SLURM_ARRAY_TASK_ID"
