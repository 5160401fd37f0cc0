# A one-node Slurm cluster of the test's own, sourced by the Slurm tests: `start_slurm_cluster DIR` starts munged,
# slurmctld and slurmd on localhost (their own ports, sockets, state and logs in DIR; nothing of the system's
# Slurm or munge is used or touched), exports SLURM_CONF and waits for the node to be idle; it returns non-zero
# with the reason in $slurm_skip_reason where the cluster cannot start. `stop_slurm_cluster` stops what it
# started. Slurm runs the test's jobs as the user who submits them, so it needs root.
slurm_skip_reason=""
slurm_dir=""

free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

start_slurm_cluster() {
  slurm_dir=$1
  local tool
  for tool in munged slurmctld slurmd sbatch squeue sinfo; do
    command -v "$tool" >/dev/null 2>&1 || [ -x "/usr/sbin/$tool" ] || { slurm_skip_reason="$tool is not installed (Debian: slurm-wlm, munge)"; return 1; }
  done
  [ "$(id -u)" -eq 0 ] || { slurm_skip_reason="slurmd must run as root to run jobs as the test's user"; return 1; }
  id munge >/dev/null 2>&1 || { slurm_skip_reason="there is no munge user (Debian's munge package makes it)"; return 1; }
  # munged insists: its socket's folder reachable by all (every folder above it too), its key readable by munge only.
  mkdir -p "$slurm_dir" && chmod 755 "$slurm_dir"
  mkdir -p "$slurm_dir/munge" "$slurm_dir/munge-key" "$slurm_dir/state" "$slurm_dir/spool" "$slurm_dir/log"
  head -c 1024 /dev/urandom >"$slurm_dir/munge-key/key"
  chown -R munge:munge "$slurm_dir/munge" "$slurm_dir/munge-key"
  chmod 755 "$slurm_dir/munge"
  chmod 700 "$slurm_dir/munge-key"
  chmod 600 "$slurm_dir/munge-key/key"
  if ! su -s /bin/sh munge -c "PATH=\$PATH:/usr/sbin munged --socket='$slurm_dir/munge/socket' --key-file='$slurm_dir/munge-key/key' \
        --pid-file='$slurm_dir/munge/pid' --log-file='$slurm_dir/munge/log' --seed-file='$slurm_dir/munge-key/seed'" >"$slurm_dir/log/munged.out" 2>&1; then
    slurm_skip_reason="munged did not start: $(tail -1 "$slurm_dir/log/munged.out")"
    return 1
  fi
  local cpus
  cpus=$(nproc)
  cat >"$slurm_dir/slurm.conf" <<EOF
ClusterName=vemxtest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$slurm_dir/munge/socket
StateSaveLocation=$slurm_dir/state
SlurmdSpoolDir=$slurm_dir/spool
SlurmctldPidFile=$slurm_dir/slurmctld.pid
SlurmdPidFile=$slurm_dir/slurmd.pid
SlurmctldLogFile=$slurm_dir/log/slurmctld.log
SlurmdLogFile=$slurm_dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF="$slurm_dir/slurm.conf"
  local sbin=/usr/sbin
  "$sbin/slurmctld" -f "$SLURM_CONF" >"$slurm_dir/log/slurmctld.out" 2>&1 || { slurm_skip_reason="slurmctld did not start: $(tail -1 "$slurm_dir/log/slurmctld.out")"; return 1; }
  "$sbin/slurmd" -f "$SLURM_CONF" -N localhost >"$slurm_dir/log/slurmd.out" 2>&1 || { slurm_skip_reason="slurmd did not start: $(tail -1 "$slurm_dir/log/slurmd.out")"; return 1; }
  local _ idle=0
  for _ in $(seq 60); do
    [ "$(sinfo --noheader --format=%t 2>/dev/null)" = "idle" ] && { idle=1; break; }
    sleep 0.5
  done
  if [ "$idle" -eq 0 ]; then
    slurm_skip_reason="the node did not come up idle in 30 s (sinfo: $(sinfo --noheader 2>&1 | head -1); $(tail -1 "$slurm_dir/log/slurmctld.log" 2>/dev/null))"
    return 1
  fi
  # A node can be idle and still unable to start a job (no way to fork its step, say): one trivial job first.
  if ! timeout 60 sbatch --wait --quiet --output=/dev/null --wrap=true >"$slurm_dir/log/probe.out" 2>&1; then
    slurm_skip_reason="the cluster did not run a trivial job in 60 s ($(tail -1 "$slurm_dir/log/probe.out"); slurmd: $(tail -1 "$slurm_dir/log/slurmd.log" 2>/dev/null))"
    return 1
  fi
}

stop_slurm_cluster() {
  [ -n "$slurm_dir" ] || return 0
  local f pid
  for f in slurmd.pid slurmctld.pid munge/pid; do
    [ -s "$slurm_dir/$f" ] || continue
    pid=$(cat "$slurm_dir/$f")
    kill "$pid" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  done
}
