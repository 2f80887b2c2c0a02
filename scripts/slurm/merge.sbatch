#!/usr/bin/env bash
# The merge after a sharded render's array job (dependency afterok): every OUT.shardK into
# OUT (and OUT.stats.json), bit for bit the unsharded render's image.
#SBATCH --job-name=mlt-merge
#SBATCH --output=%x-%j.log
set -euo pipefail
: "${MLT:?}" "${MLT_OUT:?}" "${MLT_SHARDS:?}"
base=${MLT_OUT%.*}
shards=()
for ((k = 0; k < MLT_SHARDS; k++)); do shards+=("$base.shard$k"); done
exec "$MLT" merge "$MLT_OUT" "${shards[@]}"
