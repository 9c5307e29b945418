#!/usr/bin/env bash
# Submits a Tandem batch replay to Slurm: a job array of N shards (replay-shard.sbatch) and a
# merge job (merge.sbatch) that runs only when every task succeeded
# (--dependency=afterok:<array job id>). Prints both job ids.
#
# usage: submit.sh [options] [-- extra sbatch options for both jobs]
#   -r, --recordings DIR  recordings on shared storage         (env TANDEM_RECORDINGS, required)
#   -o, --out DIR         output folder on shared storage       (env TANDEM_OUT, required)
#   -n, --shards N        number of shards                      (env TANDEM_SHARDS, default 4)
#   -c, --config FILE     configuration variant (TOML)          (env TANDEM_CONFIG)
#   -t, --tandem PATH     tandem binary, visible on the nodes   (env TANDEM_BIN, default: on PATH)
#       --cpus C          CPUs (replay threads) per task         (env TANDEM_CPUS, default 1)
#       --time T          time limit per task, sbatch syntax     (env TANDEM_TIME, default 02:00:00)
#       --partition P     partition                             (env TANDEM_PARTITION)
#       --rerun LIST      re-run only these shards (e.g. 3,7 or 2-4) into the same --out,
#                         then merge again
#       --force           submit even though --out already holds shard reports
#
# The last two lines of the output are machine-readable:
#   ARRAY_JOB_ID=<id>
#   MERGE_JOB_ID=<id>
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
recordings=${TANDEM_RECORDINGS:-}
out=${TANDEM_OUT:-}
shards=${TANDEM_SHARDS:-4}
config=${TANDEM_CONFIG:-}
tandem=${TANDEM_BIN:-}
cpus=${TANDEM_CPUS:-1}
time_limit=${TANDEM_TIME:-02:00:00}
partition=${TANDEM_PARTITION:-}
rerun=""
force=0
extra=()

die() { echo "submit: $*" >&2; exit 2; }
need() { [[ $# -ge 2 && -n $2 ]] || die "$1 needs a value"; }
while [[ $# -gt 0 ]]; do
    case $1 in
        -r|--recordings) need "$@"; recordings=$2; shift 2 ;;
        -o|--out) need "$@"; out=$2; shift 2 ;;
        -n|--shards) need "$@"; shards=$2; shift 2 ;;
        -c|--config) need "$@"; config=$2; shift 2 ;;
        -t|--tandem) need "$@"; tandem=$2; shift 2 ;;
        --cpus) need "$@"; cpus=$2; shift 2 ;;
        --time) need "$@"; time_limit=$2; shift 2 ;;
        --partition) need "$@"; partition=$2; shift 2 ;;
        --rerun) need "$@"; rerun=$2; shift 2 ;;
        --force) force=1; shift ;;
        -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        --) shift; extra=("$@"); break ;;
        *) die "unknown argument '$1' (see --help)" ;;
    esac
done

command -v sbatch >/dev/null || die "sbatch not found: run this on a Slurm submit host"
[[ -n $recordings ]] || die "give the recordings folder (-r DIR or TANDEM_RECORDINGS)"
[[ -n $out ]] || die "give the output folder (-o DIR or TANDEM_OUT)"
[[ -d $recordings ]] || die "recordings folder $recordings does not exist"
[[ $shards =~ ^[1-9][0-9]*$ ]] || die "the shard count must be a positive number (got '$shards')"
[[ $cpus =~ ^[1-9][0-9]*$ ]] || die "--cpus must be a positive number (got '$cpus')"
# Absolute paths (symlinks kept): the jobs may start elsewhere, and the recording paths as
# given are what the summary lists.
recordings=$(realpath -s "$recordings")
mkdir -p "$out/logs"
out=$(realpath -s "$out")
if [[ -n $config ]]; then
    [[ -f $config ]] || die "config $config does not exist"
    config=$(realpath -s "$config")
fi
if [[ -z $tandem ]]; then
    tandem=$(command -v tandem) || die "tandem is not on PATH: give -t /shared/path/to/tandem"
fi
[[ -x $tandem ]] || die "tandem binary $tandem is not executable"
tandem=$(realpath -s "$tandem")
count=$(find "$recordings" -name '*.mcap' \( -type f -o -type l \) | wc -l)
[[ $count -gt 0 ]] || die "no .mcap recordings below $recordings"
((shards <= count)) || echo "submit: note: $shards shards for $count recordings; some shards will be empty" >&2

shopt -s nullglob
existing=("$out"/summary.shard-*.json)
shopt -u nullglob
if [[ -z $rerun && ${#existing[@]} -gt 0 && $force -eq 0 ]]; then
    die "$out already holds ${#existing[@]} shard report(s) (${existing[0]##*/} ...): use a fresh --out, re-run some shards with --rerun K,..., or --force"
fi
if [[ -n $rerun ]]; then
    [[ $rerun =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] || die "--rerun takes shard numbers like 3,7 or 2-4 (got '$rerun')"
    for part in ${rerun//,/ }; do
        for k in ${part//-/ }; do
            ((k >= 1 && k <= shards)) || die "--rerun: shard $k is not in 1..$shards"
        done
    done
    array=$rerun
else
    array=1-$shards
fi

export TANDEM_RECORDINGS=$recordings TANDEM_OUT=$out TANDEM_SHARDS=$shards TANDEM_CONFIG=$config \
    TANDEM_BIN=$tandem
common=(--parsable --export=ALL --time="$time_limit")
[[ -n $partition ]] && common+=(--partition="$partition")

array_id=$(sbatch "${common[@]}" --array="$array" --cpus-per-task="$cpus" \
    --output="$out/logs/replay-%A_%a.out" "${extra[@]}" "$here/replay-shard.sbatch")
array_id=${array_id%%;*}
[[ $array_id =~ ^[0-9]+$ ]] || die "sbatch did not return a job id for the array: '$array_id'"
merge_id=$(sbatch "${common[@]}" --cpus-per-task=1 --dependency="afterok:$array_id" \
    --kill-on-invalid-dep=yes --output="$out/logs/merge-%j.out" "${extra[@]}" "$here/merge.sbatch")
merge_id=${merge_id%%;*}
[[ $merge_id =~ ^[0-9]+$ ]] || die "sbatch did not return a job id for the merge job: '$merge_id' (array job $array_id is queued)"

echo "replay array: job $array_id, tasks $array of $shards, over $count recordings in $recordings"
echo "merge:        job $merge_id (after every task succeeded) -> $out/summary.csv"
echo "logs:         $out/logs/"
echo "ARRAY_JOB_ID=$array_id"
echo "MERGE_JOB_ID=$merge_id"
