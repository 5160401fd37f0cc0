# Shared by the ROS 2 command-line tests (source it after cli_test_lib.sh, with $cli set to the vemx CLI):
# Cyclone DDS on loopback only (the lo interface, no multicast, the one peer 127.0.0.1), `vemx ARGS...`
# against the server start_server started, and `wait_state ID STATE SECONDS`, which waits until trial ID is
# in STATE (false after SECONDS).
export CYCLONEDDS_URI='<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex><Peers><Peer Address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
vemx() { "$cli" --server "$addr" "$@"; }
wait_state() {
  for _ in $(seq $((10 * $3))); do
    vemx --json trial list | /usr/bin/python3 -c "import json,sys; sys.exit(0 if any(t['trial_id']=='$1' and t['state']=='$2' for t in json.load(sys.stdin)) else 1)" && return 0
    sleep 0.1
  done
  return 1
}
