# The preamble of the command-line tests, sourced once a test has read its arguments:
#   . "$(dirname "$0")/../support/cli_test_lib.sh"
# It sources expect.sh (`expect`, `fail`, $failures) and server.sh (`start_server`, which sets $server_pid and
# $addr, and `stop_server`), makes the scratch folder $work and, at exit, runs the test's own `at_exit` where
# it defines one, kills the PIDs it put in the array $bg_pids, stops the server start_server started if it
# still runs (SIGTERM, or the signal in $server_exit_signal), and removes $work. `interrupt_when` Ctrl-Cs a
# command once it has written a file; `square_world` writes a world file of one square room.
support_dir=$(dirname "${BASH_SOURCE[0]}")
. "$support_dir/expect.sh"
. "$support_dir/server.sh"
work=$(mktemp -d)
server_pid=""
bg_pids=()
cli_test_cleanup() {
  declare -F at_exit >/dev/null && at_exit
  local p
  for p in "${bg_pids[@]}"; do kill "$p" 2>/dev/null; done
  [ -n "$server_pid" ] && kill "-${server_exit_signal:-TERM}" "$server_pid" 2>/dev/null && bg_pids+=("$server_pid")
  for p in "${bg_pids[@]}"; do wait "$p" 2>/dev/null; done
  rm -rf "$work"
}
trap cli_test_cleanup EXIT

# interrupt_when FILE SECONDS LOG COMMAND...: runs COMMAND in the background, its output in LOG, sends it SIGINT
# (Ctrl-C) once FILE is not empty (or SECONDS have passed) and sets rc to its exit code.
interrupt_when() {
  local file=$1 tries=$(($2 * 20)) log=$3 pid
  shift 3
  "$@" >"$log" 2>&1 &
  pid=$!
  for _ in $(seq "$tries"); do
    [ -s "$file" ] && break
    sleep 0.05
  done
  kill -INT "$pid"
  wait "$pid"
  rc=$?
}

# square_world FILE NAME HALF SPAWN WALL_SHADE: a world file of no rooms, a square of walls from -HALF to HALF on
# both axes (its walls on lines 5 to 8, the second from (HALF, -HALF) to (HALF, HALF)), spawning at +-SPAWN.
square_world() {
  local h=$3 s=$4
  cat >"$1" <<YAML
name: $2
floor_surface: floor
surfaces: [{name: wall, shade: $5}, {name: floor, shade: 0.5}]
walls:
  - {from: [-$h, -$h], to: [$h, -$h]}
  - {from: [$h, -$h], to: [$h, $h]}
  - {from: [$h, $h], to: [-$h, $h]}
  - {from: [-$h, $h], to: [-$h, -$h]}
rooms: []
spawn: [[-$s, -$s], [$s, -$s], [$s, $s], [-$s, $s], [-$s, -$s]]
YAML
}
