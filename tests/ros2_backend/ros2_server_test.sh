#!/usr/bin/env bash
# vemx-server driving a ROS 2 robot over DDS, every program a process of its own as on a real network
# (loopback only): the emulated TurtleBot3 (vemx-sim ros2 at 4x real time on /clock), the server allowed to
# drive it, the vemx CLI, and a cmd_vel subscriber (cmd_vel_probe) standing for the robot's base.
#  1. a 3-minute trial maps the building from the room it starts in; its report places the robot in that
#     room of the rooms file and names the robot and what it heard;
#  2. a second trial on the same robot is refused naming the first; one on another domain is not;
#  3. the emulator killed mid-trial: the trial ends as sensor_timeout and a zero cmd_vel is on the wire;
#  4. SIGTERM of the server mid-trial: a zero cmd_vel is the last command the robot hears;
#  5. a Jazzy robot in a namespace (TwistStamped on /tb3/cmd_vel) is driven through the server, and SIGINT
#     of the server mid-trial leaves a zero TwistStamped the last command it hears.
# Usage: ros2_server_test.sh VEMX_SERVER VEMX VEMX_SIM CMD_VEL_PROBE REPORT_SCHEMA
set -u
server_bin=$1 cli=$2 sim=$3 probe=$4 schema=$5
. "$(dirname "$0")/../support/cli_test_lib.sh"
. "$(dirname "$0")/../support/ros2_test_lib.sh"
# Domains of its own, from its process id, so that two suites running at once (two checkouts) do not meet.
domain=$((100 + ($$ % 60) * 2)) other_domain=$((101 + ($$ % 60) * 2))

start_emulator() {  # start_emulator DOMAIN [OPTION...]
  "$sim" ros2 --world eight_rooms --seed 2 --pose 6.5,2.5,0 --rate 4 --domain "$@" >"$work/emulator_$1.json" 2>"$work/emulator_$1.log" &
  emulator_pid=$!
  bg_pids+=("$emulator_pid")
}
signal_mid_trial() {  # signal_mid_trial ID SIGNAL: 4 s into trial ID's run, SIGNAL to the server, which must stop in 10 s
  wait_state "$1" running 20 || fail "$1 never ran"
  sleep 4
  kill "-$2" "$server_pid"
  for _ in $(seq 100); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$server_pid" 2>/dev/null && fail "the server did not stop on SIG$2"
  sleep 0.5
}
"$sim" rooms --world eight_rooms --out "$work/rooms.yaml" >/dev/null
# The robot starts inside east_north, 1.5 m past its doorway: which rooms a frontier explorer enters in 3
# minutes is chaotic on the wall clock (a few ms of timing change its goals: from the hall, 1.4 m before
# this doorway and facing it, 1 of 5 trials entered no room), the room it starts in is not.
ros2_host=(trial start --robot ros2 --domain "$domain" --rooms "$work/rooms.yaml" --condition frontier --seed 2 --set robot.use_sim_time=true)

# --- 1 and 2: a trial through the server; a second one on the same robot ------------------------------
start_emulator "$domain"
start_server --robots sim,ros2
"$probe" "$domain" >"$work/cmd_vel_1.txt" &
probe_pid=$!
bg_pids+=("$probe_pid")
expect "a 3-minute ros2 trial starts" 0 "trial t000001 started" -- vemx "${ros2_host[@]}" --minutes 3
wait_state t000001 running 20 || fail "t000001 never ran: $(tail -3 "$work/server.log")"
expect "a second trial on the same robot is refused naming the first" 1 "FAILED_PRECONDITION.*ros2 domain $domain namespace / is taken by trial t000001" -- \
  vemx "${ros2_host[@]}" --minutes 1
expect "the list names the robot" 0 "ros2 domain $domain namespace /" -- vemx trial list
wait_state t000001 finished 120 || fail "t000001 did not finish: $(tail -5 "$work/server.log")"
vemx report t000001 --png "$work/report" >/dev/null || fail "no report for t000001"
/usr/bin/python3 - "$work/report/report.json" "$schema" "$domain" <<'EOF' || fail "the report of the ros2 trial"
import json, sys
import jsonschema
report = json.load(open(sys.argv[1]))
jsonschema.validate(report, json.load(open(sys.argv[2])))
s, robot = report["summary"], report["robot"]
problems = []
def check(ok, what):
    if not ok: problems.append(what)
check(s["end_reason"] == "time_limit", f"end_reason {s['end_reason']}")
check(179.9 <= s["sim_time_s"] <= 181.0, f"sim_time_s {s['sim_time_s']} is not the 3 minutes of robot time")
check(s["wall_time_s"] < 100, f"wall_time_s {s['wall_time_s']}: 4x real time should take about 45 s")
check(s["coverage_m2"] > 40, f"coverage {s['coverage_m2']} m2: the building was not mapped")
check(s["path_length_m"] > 8, f"path {s['path_length_m']} m")
rooms = {r["id"]: r for r in report["rooms"]}
check("east_north" in rooms and rooms["east_north"]["entered_s"] < 0.5 and rooms["east_north"]["explored"],
      f"east_north, where the robot starts, not entered at the start and explored: {report['rooms']}")
check(report["rooms_source"] == "rooms file", str(report["rooms_source"]))
check(robot["kind"] == "ros2" and robot["details"]["domain"] == sys.argv[3] and robot["details"]["clock"] == "/clock", str(robot["details"]))
rates = {t["name"]: t["rate_hz"] for t in robot["topics"]}
check(abs(rates.get("/scan", 0) - 5.0) < 0.3, f"scan rate {rates.get('/scan')} Hz of robot time, not 5")
check(abs(rates.get("/odom", 0) - 50.0) < 3, f"odom rate {rates.get('/odom')} Hz of robot time, not 50")
# A command at each scan (5 Hz) and at least every tick (10 Hz): between 10 and 15 Hz.
check(9.5 < rates.get("/cmd_vel", 0) < 15.5, f"cmd_vel rate {rates.get('/cmd_vel')} Hz, not at each scan and at least at the 10 Hz tick")
check(robot["rejected"] == {}, str(robot["rejected"]))
if problems:
    print("\n".join(problems)); sys.exit(1)
print(f"ok   the ros2 trial's report: {s['coverage_m2']:.0f} m2, {s['path_length_m']:.1f} m, rooms {[r['id'] for r in report['rooms']]}, {s['wall_time_s']:.0f} s wall")
EOF
tail -1 "$work/cmd_vel_1.txt" | awk '{ if ($2 != 0 || $3 != 0) exit 1 }' || fail "the last cmd_vel after the trial was not zero: $(tail -1 "$work/cmd_vel_1.txt")"
expect "a trial on another domain is not the same robot" 0 "started" -- vemx trial start --robot ros2 --domain "$other_domain" --condition frontier --minutes 1 --set robot.connect_timeout_s=0.5
wait_state t000002 failed 20 || fail "a trial with no robot on its domain did not fail"
expect "a silent robot fails the trial, naming the topics" 0 "nothing heard on /scan" -- vemx --json trial list

# --- 3: the emulator killed mid-trial -----------------------------------------------------------------
expect "a trial to kill the robot under" 0 "started" -- vemx "${ros2_host[@]}" --minutes 5
wait_state t000003 running 20 || fail "t000003 never ran"
sleep 3
heard_before=$(wc -l <"$work/cmd_vel_1.txt")
kill -KILL "$emulator_pid"
killed=$(date +%s%N)
wait "$emulator_pid" 2>/dev/null
zero_after_ms=""
for _ in $(seq 100); do  # the first zero command heard after the kill
  if tail -n +"$((heard_before + 1))" "$work/cmd_vel_1.txt" | awk '$2 == 0 && $3 == 0 { found = 1 } END { exit !found }'; then
    zero_after_ms=$((($(date +%s%N) - killed) / 1000000))
    break
  fi
  sleep 0.02
done
if [ -z "$zero_after_ms" ]; then
  fail "no zero cmd_vel on the wire within 2 s of the robot's death; heard after it: $(tail -n +"$((heard_before + 1))" "$work/cmd_vel_1.txt" | head -5)"
elif [ "$zero_after_ms" -gt 1500 ]; then
  fail "the zero cmd_vel came ${zero_after_ms} ms after the robot's death (limit 1500 ms)"
else
  echo "ok   a zero cmd_vel on the wire ${zero_after_ms} ms after the robot's death (robot.sensor_timeout_s 1)"
fi
wait_state t000003 finished 10 || fail "t000003 did not end after its robot died"
expect "the robot gone ends the trial as sensor_timeout" 0 '"end_reason":"sensor_timeout"' -- vemx --json trial list
grep -q "sensor_timeout on domain $domain" "$work/server.log" || fail "the server did not log the sensor timeout"

# --- 4: SIGTERM of the server mid-trial -----------------------------------------------------------------
start_emulator "$domain"
moving_before=$(awk '$2 != 0 || $3 != 0' "$work/cmd_vel_1.txt" | wc -l)
expect "a trial to stop the server under" 0 "started" -- vemx "${ros2_host[@]}" --minutes 5
signal_mid_trial t000004 TERM
[ "$(awk '$2 != 0 || $3 != 0' "$work/cmd_vel_1.txt" | wc -l)" -gt "$moving_before" ] || fail "t000004 never drove the robot"
tail -1 "$work/cmd_vel_1.txt" | awk '{ if ($2 != 0 || $3 != 0) exit 1 }' || fail "the last cmd_vel after SIGTERM was not zero: $(tail -1 "$work/cmd_vel_1.txt")"
grep -q "trial t000004 interrupted" "$work/server.log" || fail "t000004 was not interrupted: $(tail -3 "$work/server.log")"

# --- 5: a Jazzy robot in a namespace; SIGINT of the server mid-trial ------------------------------------
kill -TERM "$emulator_pid"
wait "$emulator_pid" 2>/dev/null
start_emulator "$domain" --namespace tb3 --stamped
start_server --robots sim,ros2  # its log, server.log again, from the start
"$probe" "$domain" stamped tb3 >"$work/cmd_vel_2.txt" &
bg_pids+=("$!")
jazzy_trial=(trial start --robot ros2 --domain "$domain" --namespace tb3 --condition frontier --seed 2 --set robot.use_sim_time=true --set robot.cmd_vel_stamped=true)
expect "a 1-minute trial on the namespaced Jazzy robot starts" 0 "trial t000005 started" -- vemx "${jazzy_trial[@]}" --minutes 1
wait_state t000005 finished 60 || fail "t000005 did not finish: $(tail -5 "$work/server.log")"
vemx report t000005 --png "$work/report_5" >/dev/null || fail "no report for t000005"
/usr/bin/python3 - "$work/report_5/report.json" <<'EOF' || fail "the report of the namespaced trial"
import json, sys
report = json.load(open(sys.argv[1]))
s, robot = report["summary"], report["robot"]
problems = []
def check(ok, what):
    if not ok: problems.append(what)
check(s["end_reason"] == "time_limit", f"end_reason {s['end_reason']}")
check(s["path_length_m"] > 1.0, f"path {s['path_length_m']} m: the robot did not obey TwistStamped on /tb3/cmd_vel")
check(robot["details"]["namespace"] == "tb3" and robot["details"]["cmd_vel"] == "geometry_msgs/msg/TwistStamped", str(robot["details"]))
names = sorted(t["name"] for t in robot["topics"])
for topic in ("/tb3/scan", "/tb3/odom", "/tb3/cmd_vel", "/clock"):
    check(topic in names, f"{topic} not among the topics heard: {names}")
check(not any(n in ("/scan", "/odom", "/cmd_vel") for n in names), f"topics outside the namespace: {names}")
check(report["rooms"] == [], f"no rooms file, yet rooms {report['rooms']} ({report['rooms_source']})")
if problems:
    print("\n".join(problems)); sys.exit(1)
print(f"ok   the namespaced Jazzy trial: {s['path_length_m']:.1f} m driven by TwistStamped on /tb3/cmd_vel")
EOF
awk '$2 != 0 || $3 != 0' "$work/cmd_vel_2.txt" | grep -q . || fail "no moving TwistStamped heard on /tb3/cmd_vel"
awk '$4 != "base_link"' "$work/cmd_vel_2.txt" | grep -q . && fail "a TwistStamped not in base_link: $(awk '$4 != "base_link"' "$work/cmd_vel_2.txt" | head -1)"
expect "a trial to interrupt the server under" 0 "started" -- vemx "${jazzy_trial[@]}" --minutes 5
signal_mid_trial t000006 INT
tail -1 "$work/cmd_vel_2.txt" | awk '{ if ($2 != 0 || $3 != 0) exit 1 }' || fail "the last TwistStamped after SIGINT was not zero: $(tail -1 "$work/cmd_vel_2.txt")"
grep -q "trial t000006 interrupted" "$work/server.log" || fail "t000006 was not interrupted: $(tail -3 "$work/server.log")"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
