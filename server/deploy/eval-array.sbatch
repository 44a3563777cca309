#!/bin/bash
# `studio eval` as a Slurm job array: array task K runs shard K of N of the evaluation (N the
# array's size) and writes its JSON Lines under $RESULTS; once every task has ended,
# `studio eval merge results/shard-*.jsonl` prints the report one machine would have printed.
# README, "Campaigns beyond one machine".
#
#   sbatch server/deploy/eval-array.sbatch                   # from the repository's root
#   sbatch --array=0-15 server/deploy/eval-array.sbatch      # 16 shards
#   EVAL_ARGS="--task drawer --trials 200" sbatch --export=ALL server/deploy/eval-array.sbatch
#
#SBATCH --job-name=ec-studio-eval
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail

STUDIO=${STUDIO:-target/release/studio}
EVAL_ARGS=${EVAL_ARGS:---suite paper --trials 20}
RESULTS=${RESULTS:-results}
: "${SLURM_ARRAY_TASK_ID:?run it as an array job: sbatch --array=0-N-1 $0}"
SHARDS=${SLURM_ARRAY_TASK_COUNT:?run it as an array job: sbatch --array=0-N-1 $0}
# Shards are numbered from 0 whatever the array's first index; the array must be contiguous
# (--array=A-B, no step), or indices and shards would not match.
MIN=${SLURM_ARRAY_TASK_MIN:-0}
if [ -n "${SLURM_ARRAY_TASK_MAX:-}" ] && [ $((SLURM_ARRAY_TASK_MAX - MIN + 1)) -ne "$SHARDS" ]; then
    echo "the array must be contiguous (--array=A-B): $SHARDS tasks from $MIN to $SLURM_ARRAY_TASK_MAX" >&2
    exit 2
fi
K=$((SLURM_ARRAY_TASK_ID - MIN))

mkdir -p "$RESULTS"
# shellcheck disable=SC2086 # EVAL_ARGS is words on purpose
exec "$STUDIO" eval $EVAL_ARGS --jobs "${SLURM_CPUS_PER_TASK:-2}" \
    --shard "$K/$SHARDS" --out "$RESULTS/shard-$K-of-$SHARDS.jsonl"
