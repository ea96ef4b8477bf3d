#!/usr/bin/env bash
# `labbra batch` as a Slurm job array on a real Slurm: munged, slurmctld and slurmd (Debian's
# munge and slurm-wlm) form a one-node cluster on localhost, started and stopped by this test. A
# small manifest is rendered once locally and once as an array of 3 shards through sbatch; every
# task must succeed and the union of the shards must equal the local run, byte for byte.
# usage: slurm_test.sh LABBRA_CLI WORK_DIR
set -euo pipefail
labbra="$1"
work="$2"
for tool in munged slurmctld slurmd sbatch sinfo; do
  command -v "$tool" >/dev/null || { echo "slurm_test: '$tool' is missing (Debian: apt-get install slurm-wlm munge)"; exit 1; }
done
[ "$(id -u)" = 0 ] || { echo "slurm_test: the daemons of a one-node cluster need root"; exit 1; }

rm -rf "$work"
mkdir -p "$work/state" "$work/spool" "$work/corpus"
cd "$work"
cleanup() {
  for daemon in slurmd slurmctld munged; do
    if [ -f "$work/$daemon.pid" ]; then kill "$(cat "$work/$daemon.pid")" 2>/dev/null || true; fi
  done
}
trap cleanup EXIT
fail() {
  echo "slurm_test: $*"
  for log in slurmctld.log slurmd.log munged.log; do [ -f "$log" ] && { echo "--- $log"; tail -n 20 "$log"; }; done
  exit 1
}

# munge: a fresh key, a private socket (so a system munged, if any, is left alone).
head -c 1024 /dev/urandom >munge.key
chmod 400 munge.key
munged --force --key-file="$work/munge.key" --socket="$work/munge.socket" --log-file="$work/munged.log" \
  --pid-file="$work/munged.pid" --seed-file="$work/munged.seed"

cat >slurm.conf <<CONF
ClusterName=labbratest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$work/munge.socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName=labbra-node NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -i
slurmd -N labbra-node
for _ in $(seq 1 60); do
  [ "$(sinfo -h -o %T 2>/dev/null | head -n 1)" = idle ] && break
  sleep 1
done
[ "$(sinfo -h -o %T 2>/dev/null | head -n 1)" = idle ] || fail "the node did not come up"

cat >corpus/manifest.jsonl <<'JSONL'
{"id": "u1", "text": "Ciao.", "size": "128x128"}
{"id": "u2", "text": "Buongiorno a tutti.", "voice": "lp", "size": "128x128"}
{"id": "u3", "text": "La pappa col pomodoro.", "size": "128x128", "seed": 3}
{"id": "u4", "text": "Perché no?", "size": "128x128", "view": "profile"}
{"id": "u5", "text": "Un'altra frase.", "size": "128x128", "fps": 30}
{"id": "u6", "text": "Arrivederci!", "voice": "lp", "size": "128x128"}
JSONL
"$labbra" batch corpus/manifest.jsonl -o local >local.log 2>&1 || fail "the local run failed: $(cat local.log)"

"$labbra" batch --slurm-script corpus/manifest.jsonl -o array --shards 3 --cpus 1 --time 00:20:00 >job.sh
timeout 600 sbatch --wait job.sh >sbatch.log 2>&1 || fail "the job array failed: $(cat sbatch.log)"
for i in 1 2 3; do
  log=$(ls array/slurm-*_"$i".out 2>/dev/null | head -n 1)
  [ -n "$log" ] || fail "no log of array task $i"
  grep -q "items in this shard ($i of 3)" "$log" || fail "task $i did not run shard $i/3: $(cat "$log")"
done
diff -r --exclude='slurm-*' --exclude='failures*' --exclude=.index.lock array local >diff.log ||
  fail "the shards' union differs from the local run: $(head -n 20 diff.log)"
[ "$(wc -l <array/index.jsonl)" = 6 ] || fail "index.jsonl does not list the 6 items"
echo "slurm_test: 3 array tasks on a one-node Slurm, union identical to the local run"
