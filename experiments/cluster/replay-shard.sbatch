#!/usr/bin/env bash
# One task of a Tandem batch-replay job array: task K replays shard K/N of the recordings and
# writes $TANDEM_OUT/summary.shard-K-of-N.json (atomically: temporary file, then rename).
#
# Submit it with submit.sh (which also queues the merge job), or by hand:
#   TANDEM_RECORDINGS=/shared/recs TANDEM_OUT=/shared/out TANDEM_SHARDS=16 \
#     sbatch --array=1-16 --output=/shared/out/logs/replay-%A_%a.out replay-shard.sbatch
# Re-run failed shards only (same environment): sbatch --array=3,7 ... replay-shard.sbatch
#
# Environment (all exported to the job by sbatch):
#   TANDEM_RECORDINGS  recordings folder on shared storage (required; use the same path string
#                      everywhere: it is written in the report and in the list digest)
#   TANDEM_OUT         output folder on shared storage (required)
#   TANDEM_SHARDS      N, the number of shards; array indices must be 1..N (required)
#   TANDEM_CONFIG      configuration variant (TOML) on shared storage (optional)
#   TANDEM_BIN         tandem binary (default: tandem on PATH)
#   TANDEM_THREADS     replay threads (default: $SLURM_CPUS_PER_TASK, else 1)
#SBATCH --job-name=tandem-replay
#SBATCH --cpus-per-task=1
#SBATCH --requeue
set -euo pipefail

die() { echo "replay-shard: $*" >&2; exit 2; }
: "${SLURM_ARRAY_TASK_ID:?replay-shard: not a job array task (submit with sbatch --array=1-N)}"
[[ -n ${TANDEM_RECORDINGS:-} ]] || die "TANDEM_RECORDINGS is not set"
[[ -n ${TANDEM_OUT:-} ]] || die "TANDEM_OUT is not set"
[[ ${TANDEM_SHARDS:-} =~ ^[1-9][0-9]*$ ]] || die "TANDEM_SHARDS must be the shard count N (got '${TANDEM_SHARDS:-}')"
[[ -d $TANDEM_RECORDINGS ]] || die "recordings folder $TANDEM_RECORDINGS is not visible on $(hostname) (shared storage?)"
tandem=${TANDEM_BIN:-tandem}
command -v "$tandem" >/dev/null || die "tandem binary '$tandem' not found on $(hostname)"
threads=${TANDEM_THREADS:-${SLURM_CPUS_PER_TASK:-1}}

# `--shard slurm/N`: K is SLURM_ARRAY_TASK_ID itself, so a re-submitted subset of the array
# (sbatch --array=3) still replays shard 3/N (plain `--shard slurm` would take the re-run's
# own task count as N).
args=(replay "$TANDEM_RECORDINGS" --shard "slurm/$TANDEM_SHARDS" --report "$TANDEM_OUT/summary.csv"
      --threads "$threads")
if [[ -n ${TANDEM_CONFIG:-} ]]; then
    [[ -f $TANDEM_CONFIG ]] || die "config $TANDEM_CONFIG is not visible on $(hostname)"
    args+=(--config "$TANDEM_CONFIG")
fi
mkdir -p "$TANDEM_OUT"
echo "task $SLURM_ARRAY_TASK_ID/$TANDEM_SHARDS of job ${SLURM_ARRAY_JOB_ID:-?} on $(hostname): $tandem ${args[*]}"
exec "$tandem" "${args[@]}"
