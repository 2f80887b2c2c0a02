#!/usr/bin/env bash
# One shard of a sharded render: array task K renders shard K of N and writes OUT.shardK.
# Submitted by scripts/slurm/submit-render (which sets MLT, MLT_OUT, MLT_SHARDS and
# MLT_ARGS); a task that fails leaves no shard file, and the merge names it as missing.
#SBATCH --job-name=mlt-shard
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
: "${MLT:?}" "${MLT_OUT:?}" "${MLT_SHARDS:?}" "${MLT_ARGS:?}" "${SLURM_ARRAY_TASK_ID:?}"
read -r -a args <<< "$MLT_ARGS"
threads=${SLURM_CPUS_PER_TASK:-0}
exec "$MLT" render "${args[@]}" --threads "$threads" --quiet -o "$MLT_OUT" \
    --shard "$SLURM_ARRAY_TASK_ID/$MLT_SHARDS"
