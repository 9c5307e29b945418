#!/usr/bin/env bash
# Joins the shard reports of a Tandem batch replay into $TANDEM_OUT/summary.csv, byte-identical
# to the summary a one-machine `tandem replay $TANDEM_RECORDINGS --report summary.csv` writes.
# `tandem report merge` refuses (and this job fails) when a shard is missing or duplicated, or
# came from another recording list, config or Tandem version; the message names the file.
#
# Queued by submit.sh after the array with --dependency=afterok:<array job id>, or by hand:
#   TANDEM_OUT=/shared/out sbatch --dependency=afterok:1234 --kill-on-invalid-dep=yes merge.sbatch
#
# Environment: TANDEM_OUT (required), TANDEM_BIN (default: tandem on PATH),
#              TANDEM_MERGED (default: $TANDEM_OUT/summary.csv).
#SBATCH --job-name=tandem-merge
#SBATCH --cpus-per-task=1
set -euo pipefail

[[ -n ${TANDEM_OUT:-} ]] || { echo "merge: TANDEM_OUT is not set" >&2; exit 2; }
tandem=${TANDEM_BIN:-tandem}
merged=${TANDEM_MERGED:-$TANDEM_OUT/summary.csv}
echo "merging the shard reports in $TANDEM_OUT on $(hostname) into $merged"
exec "$tandem" report merge "$TANDEM_OUT" --out "$merged"
