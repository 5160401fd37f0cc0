# Shared by the server's command-line tests (source it after setting $server_bin and $work):
# `start_server [FLAGS...]` starts vemx-server on a free loopback port with its data in $work/data and sets
# $server_pid and $addr; `stop_server` sends SIGTERM and returns the server's exit code.
start_server() {
  : >"$work/server.log"
  "$server_bin" --listen 127.0.0.1:0 --data "$work/data" --workers 2 "$@" >"$work/server.log" 2>&1 &
  server_pid=$!
  port=""
  for _ in $(seq 200); do
    port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$work/server.log")
    [ -n "$port" ] && break
    sleep 0.05
  done
  [ -n "$port" ] || { fail "server did not start"; cat "$work/server.log"; exit 1; }
  addr="127.0.0.1:$port"
}
stop_server() {
  kill -TERM "$server_pid"
  wait "$server_pid"
  local rc=$?
  server_pid=""
  return $rc
}
