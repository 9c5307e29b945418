#!/usr/bin/env bash
# Batch replay on a real single-node Slurm cluster (issue 9).
#
# Installs Debian's slurmctld, slurmd, slurm-client and munge when missing, starts a private
# munged (own key and socket under a temporary folder; /etc/munge is not touched) and a
# one-node, one-partition Slurm (own slurm.conf, ports, state and spool folders, via
# SLURM_CONF), then, with experiments/cluster/submit.sh:
#   1. submits a job array of 4 shards over the golden recordings (recordings/golden/*.mcap;
#      when there are none, recordings this script makes) plus the merge job
#      (--dependency=afterok), waits, and compares the merged summary byte for byte (cmp)
#      with a one-machine `tandem replay DIR --report single.csv`;
#   2. re-runs one shard whose task fails: the merge job must not run;
#   3. deletes shard 3's report, re-runs only shard 3 (`submit.sh --rerun 3`, i.e.
#      `sbatch --array=3`) and checks the new merge is still byte-identical;
#   4. runs the array with a configuration variant (`-c variant.toml`) and compares with a
#      one-machine `tandem replay --config variant.toml`.
# The daemons are stopped and the temporary folder removed at exit (KEEP=1 keeps it).
#
# Exit status: 0 passed; 1 failed; 77 skipped (the packages cannot be installed, or not root
# where they are missing) after printing a line starting with "SKIPPED:". 77 is not a pass.
#
# Environment: TANDEM_BIN (default: build tandem-cli with cargo), SLURM_TEST_RECORDINGS
# (folder of .mcap to use instead of recordings/golden), SLURM_TEST_TIMEOUT (seconds to wait
# for all jobs of one submission, default 1800), SLURM_TEST_PORTS ("ctld slurmd", default
# "16817 16818"), KEEP=1.
set -euo pipefail

SKIP=77
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
t0=$SECONDS
say() { echo "[slurm-test $((SECONDS - t0))s] $*"; }
skip() { echo "SKIPPED: slurm batch-replay test: $*"; exit "$SKIP"; }

# ---------------------------------------------------------------- packages
have_slurm() {
    local c
    for c in slurmctld slurmd sbatch squeue sinfo scontrol munged munge unmunge; do
        command -v "$c" >/dev/null 2>&1 || [[ -x /usr/sbin/$c ]] || return 1
    done
}
export PATH=$PATH:/usr/sbin:/sbin
if ! have_slurm; then
    [[ $(id -u) -eq 0 ]] || skip "slurmctld/slurmd/slurm-client/munge are not installed and this is not root"
    command -v apt-get >/dev/null || skip "slurm packages missing and no apt-get to install them"
    say "installing slurmctld slurmd slurm-client munge (apt-get)"
    if ! { timeout 600 apt-get update -qq &&
           DEBIAN_FRONTEND=noninteractive timeout 1200 apt-get install -y -qq --no-install-recommends \
               slurmctld slurmd slurm-client munge; } >/tmp/tandem-slurm-apt.log 2>&1; then
        tail -n 15 /tmp/tandem-slurm-apt.log
        skip "apt-get could not install slurmctld slurmd slurm-client munge (log above, /tmp/tandem-slurm-apt.log)"
    fi
    have_slurm || skip "slurm packages installed but their programs are missing"
fi
[[ $(id -u) -eq 0 ]] || skip "the test runs slurmd as root (SlurmdUser=root) and must be run as root"
say "$(slurmctld -V), munge $(munged -V 2>&1 | awk '{print $2; exit}')"

# ---------------------------------------------------------------- tandem
if [[ -n ${TANDEM_BIN:-} ]]; then
    tandem=$(realpath "$TANDEM_BIN")
else
    say "building tandem-cli"
    (cd "$repo" && cargo build -p tandem-cli --locked --quiet) ||
        { echo "FAILED: slurm batch-replay test: cargo build -p tandem-cli failed" >&2; exit 1; }
    tandem="${CARGO_TARGET_DIR:-$repo/target}/debug/tandem"
    tandem=$(realpath "$tandem")
fi
[[ -x $tandem ]] || { echo "FAILED: slurm batch-replay test: no tandem binary at $tandem" >&2; exit 1; }

# ---------------------------------------------------------------- scratch, cleanup
work=$(mktemp -d /tmp/tandem-slurm.XXXXXX)
chmod 755 "$work"
pids=()
jobs_submitted=()
dump_logs() {
    local f
    for f in "$work"/log/slurmctld.log "$work"/log/slurmd.log "$work"/log/munged.log \
             "$work"/log/slurmctld.stderr "$work"/log/slurmd.stderr; do
        [[ -s $f ]] || continue
        echo "---- tail of $f"
        tail -n 40 "$f"
    done
    for f in "$work"/out*/logs/*.out; do
        [[ -s $f ]] || continue
        echo "---- $f"
        tail -n 20 "$f" | tr '\r' '\n' | tail -n 20
    done
}
fail() {
    echo "FAILED: slurm batch-replay test: $*" >&2
    dump_logs >&2
    exit 1
}
cleanup() {
    local rc=$?
    set +e
    if [[ ${#jobs_submitted[@]} -gt 0 ]] && [[ -n ${SLURM_CONF:-} ]]; then
        timeout 10 scancel "${jobs_submitted[@]}" >/dev/null 2>&1
    fi
    # Stop what this script started, newest first: slurmd, slurmctld, munged.
    local i p
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        p=${pids[i]}
        kill -TERM "$p" 2>/dev/null || continue
        for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
        kill -KILL "$p" 2>/dev/null
        wait "$p" 2>/dev/null
    done
    if [[ ${KEEP:-0} == 1 ]]; then
        echo "[slurm-test] kept $work"
    else
        rm -rf "$work"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# wait_for SECONDS WHAT COMMAND...: polls COMMAND every half second.
wait_for() {
    local limit=$1 what=$2 start=$SECONDS
    shift 2
    until "$@" >/dev/null 2>&1; do
        ((SECONDS - start < limit)) || fail "timed out after ${limit}s waiting for $what"
        sleep 0.5
    done
}
alive() { kill -0 "$1" 2>/dev/null; }

# ---------------------------------------------------------------- munge
mkdir -p "$work"/munge "$work"/log "$work"/state "$work"/spool "$work"/out
chmod 700 "$work"/munge
key=$work/munge/munge.key
if ! mungekey --create --keyfile="$key" 2>/dev/null; then
    dd if=/dev/urandom bs=1 count=1024 of="$key" status=none
fi
chmod 400 "$key"
socket=$work/munge/munge.socket.2
munged --foreground --force --key-file="$key" --socket="$socket" --pid-file="$work/munge/munged.pid" \
    --log-file="$work/log/munged.log" --seed-file="$work/munge/munged.seed" \
    >"$work/log/munged.stderr" 2>&1 &
pids+=($!)
munge_ok() { alive "${pids[0]}" && munge -S "$socket" -n | unmunge -S "$socket"; }
wait_for 20 "munged to answer on $socket" munge_ok
say "munged up (private key and socket)"

# ---------------------------------------------------------------- slurm.conf
host=$(hostname -s)
read -r ctld_port slurmd_port <<<"${SLURM_TEST_PORTS:-16817 16818}"
for p in "$ctld_port" "$slurmd_port"; do
    if command -v ss >/dev/null && ss -Hltn "sport = :$p" | grep -q .; then
        fail "port $p is in use (set SLURM_TEST_PORTS=\"ctld slurmd\")"
    fi
done
cpus=$(nproc)
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<EOF
# Single-node test cluster for tests/slurm/run.sh (generated).
ClusterName=tandemtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No cgroups (containers): Linux /proc process tracking, no task binding, no accounting.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
# No mail (the default MailProg is not installed).
MailProg=/bin/true
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# Use the node as configured here even if the hardware reports otherwise.
SlurmdParameters=config_overrides
ReturnToService=2
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2
DependencyParameters=kill_invalid_depend
# Keep finished jobs visible to scontrol (no accounting database to ask).
MinJobAge=3600
MaxArraySize=1001
SlurmctldTimeout=30
SlurmdTimeout=60
InactiveLimit=0
KillWait=5
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=tandem Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

# ---------------------------------------------------------------- daemons
slurmctld -D -c -f "$SLURM_CONF" >"$work/log/slurmctld.stderr" 2>&1 &
pids+=($!)
ctld_pid=${pids[-1]}
ctld_ok() { alive "$ctld_pid" && timeout 20 scontrol ping | grep -q 'is UP'; }
wait_for 60 "slurmctld to answer 'scontrol ping'" ctld_ok
say "slurmctld up on port $ctld_port"
slurmd -D -N "$host" -f "$SLURM_CONF" >"$work/log/slurmd.stderr" 2>&1 &
pids+=($!)
slurmd_pid=${pids[-1]}
node_idle() {
    alive "$slurmd_pid" && alive "$ctld_pid" && [[ $(timeout 20 sinfo -h -n "$host" -o %T 2>/dev/null) == idle ]]
}
wait_for 90 "node $host to be idle in sinfo (now: $(sinfo -h -n "$host" -o %T 2>&1))" node_idle
say "node $host idle ($cpus CPUs), partition tandem"

# ---------------------------------------------------------------- recordings
recs=${SLURM_TEST_RECORDINGS:-$repo/recordings/golden}
shopt -s nullglob
golden=("$recs"/*.mcap)
shopt -u nullglob
if [[ ${#golden[@]} -eq 0 ]]; then
    recs=$work/recordings
    mkdir -p "$recs"
    say "no recordings in ${SLURM_TEST_RECORDINGS:-recordings/golden}: making 6 in $recs"
    for seed in 1 2 3 4 5 6; do
        "$tandem" run --quiet --record "$recs/trial-$seed.mcap" --seed "$seed" --duration 20 >/dev/null ||
            fail "tandem run --seed $seed failed"
    done
fi
recs=$(realpath -s "$recs")
count=$(find "$recs" -name '*.mcap' | wc -l)

say "one-machine reference: tandem replay $recs --report single.csv"
"$tandem" replay "$recs" --report "$work/single.csv" --threads "$cpus" >/dev/null 2>"$work/log/single.stderr" ||
    { cat "$work/log/single.stderr" >&2; fail "one-machine tandem replay failed"; }

# ---------------------------------------------------------------- jobs
timeout_s=${SLURM_TEST_TIMEOUT:-1800}
# job_states ID...: one "JobId ArrayTaskId State ExitCode" line per job / array task.
job_states() {
    local id
    for id in "$@"; do
        timeout 20 scontrol -o show job "$id" 2>/dev/null | awk '{
            id = ""; task = "-"; st = ""; ec = "";
            for (i = 1; i <= NF; i++) {
                split($i, kv, "=");
                if (kv[1] == "JobId") id = kv[2];
                else if (kv[1] == "ArrayTaskId") task = kv[2];
                else if (kv[1] == "JobState") st = kv[2];
                else if (kv[1] == "ExitCode") ec = kv[2];
            }
            print id, task, st, ec }'
    done
}
all_final() {
    local states
    states=$(job_states "$@")
    [[ -n $states ]] || return 1
    ! awk '{print $3}' <<<"$states" | grep -qvE '^(COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED)$'
}
# wait_jobs ID...: waits until every job is final, printing squeue now and then.
wait_jobs() {
    local start=$SECONDS last=-100
    until all_final "$@"; do
        if ((SECONDS - start >= timeout_s)); then
            timeout 20 squeue -a -o '%.10i %.14j %.10T %.10M %R' >&2 || true
            job_states "$@" >&2
            fail "timed out after ${timeout_s}s waiting for jobs $*"
        fi
        alive "$ctld_pid" || fail "slurmctld died"
        alive "$slurmd_pid" || fail "slurmd died"
        if ((SECONDS - last >= 30)); then
            last=$SECONDS
            timeout 20 squeue -h -o '  %i %j %T %M %R' | sed 's/^/  queue:/' || true
        fi
        sleep 1
    done
}
# submit ARGS...: runs submit.sh, sets array_id and merge_id.
submit() {
    local text
    text=$("$repo/experiments/cluster/submit.sh" -r "$recs" -o "${out:-$work/out}" -n 4 -t "$tandem" --cpus 1 \
        --time 00:30:00 --partition tandem "$@") || fail "submit.sh $* failed: $text"
    echo "$text" | sed 's/^/  /'
    array_id=$(sed -n 's/^ARRAY_JOB_ID=//p' <<<"$text")
    merge_id=$(sed -n 's/^MERGE_JOB_ID=//p' <<<"$text")
    [[ -n $array_id && -n $merge_id ]] || fail "submit.sh printed no job ids: $text"
    jobs_submitted+=("$array_id" "$merge_id")
}
expect_all_completed() {
    local states
    states=$(job_states "$@")
    echo "$states" | sed 's/^/  job /'
    if awk '$3 != "COMPLETED" || $4 != "0:0"' <<<"$states" | grep -q .; then
        fail "not every job completed with exit code 0:0: $(tr '\n' ';' <<<"$states")"
    fi
}

say "1) job array of 4 shards over $count recordings + merge job (afterok)"
submit
wait_jobs "$array_id" "$merge_id"
expect_all_completed "$array_id" "$merge_id"
[[ $(job_states "$array_id" | wc -l) -eq 4 ]] || fail "expected 4 array tasks: $(job_states "$array_id")"
for k in 1 2 3 4; do
    [[ -s $work/out/summary.shard-$k-of-4.json ]] || fail "shard report summary.shard-$k-of-4.json missing"
done
[[ -s $work/out/summary.csv ]] || fail "merge job wrote no $work/out/summary.csv"
cmp "$work/single.csv" "$work/out/summary.csv" ||
    { diff "$work/single.csv" "$work/out/summary.csv" | head -n 20 >&2; fail "merged report differs from the one-machine report"; }
say "merged summary.csv is byte-identical to the one-machine report ($(wc -l <"$work/single.csv") lines)"

say "2) a failing task (shard 2 with /bin/false as tandem): the merge job must not run"
cp "$work/out/summary.csv" "$work/merged-1.csv"
rm "$work/out/summary.csv"
merges_before=$(find "$work/out/logs" -name 'merge-*.out' | wc -l)
tandem_real=$tandem
tandem=/bin/false
submit --rerun 2
tandem=$tandem_real
wait_jobs "$array_id" "$merge_id"
read -r _ _ st ec < <(job_states "$array_id")
[[ $st == FAILED ]] || fail "the task running /bin/false ended $st ($ec), expected FAILED"
read -r _ _ st ec < <(job_states "$merge_id")
[[ $st == CANCELLED ]] || fail "the merge job after a failed task ended $st ($ec), expected CANCELLED (afterok never satisfied)"
[[ ! -e $work/out/summary.csv ]] || fail "a merge ran although a task failed"
[[ $(find "$work/out/logs" -name 'merge-*.out' | wc -l) -eq $merges_before ]] || fail "the merge job ran although a task failed"
say "task FAILED, merge job CANCELLED without running"

say "3) re-run only shard 3 (its report deleted) with submit.sh --rerun 3, then merge again"
rm "$work/out/summary.shard-3-of-4.json"
submit --rerun 3
wait_jobs "$array_id" "$merge_id"
expect_all_completed "$array_id" "$merge_id"
read -r _ task _ _ < <(job_states "$array_id")
[[ $task == 3 ]] || fail "the re-run array task is $task, expected 3"
cmp "$work/single.csv" "$work/out/summary.csv" || fail "merge after re-running shard 3 differs from the one-machine report"
[[ ! -e $work/out/summary.shard-1-of-1.json ]] || fail "the re-run task wrote a 1-of-1 shard report"
say "re-run of shard 3 merged byte-identical again"

say "4) a configuration variant (--config) through the array, into a fresh output folder"
printf '[planner]\ntheta_d = 0.06\n' >"$work/variant.toml"
"$tandem" replay "$recs" --config "$work/variant.toml" --report "$work/single-variant.csv" --threads "$cpus" \
    >/dev/null 2>"$work/log/single-variant.stderr" ||
    { cat "$work/log/single-variant.stderr" >&2; fail "one-machine tandem replay --config failed"; }
out=$work/out-variant
submit -c "$work/variant.toml"
wait_jobs "$array_id" "$merge_id"
expect_all_completed "$array_id" "$merge_id"
cmp "$work/single-variant.csv" "$out/summary.csv" ||
    { diff "$work/single-variant.csv" "$out/summary.csv" | head -n 20 >&2; fail "merged variant report differs from the one-machine variant report"; }
say "merged variant summary is byte-identical to the one-machine variant replay"

say "PASSED: Slurm job array (4 shards) + afterok merge == one-machine replay; failed task blocks the merge; single-shard re-run; config variant ($((SECONDS - t0))s)"
