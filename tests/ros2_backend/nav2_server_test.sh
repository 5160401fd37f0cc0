#!/usr/bin/env bash
# vemx-server exploring through Nav2 on the SLAM map, every program a process of its own (loopback only):
# the emulated TurtleBot3 playing Nav2 and SLAM (vemx-sim ros2 --nav2 --slam at 4x real time, its first
# goal aborted on purpose), the server, the CLI, a cmd_vel subscriber, a DDS graph view and a resume
# publisher standing for the robot's people.
#  1. a 3-minute trial with robot.drive nav2 and robot.map_source topic maps the building on /map from the
#     room it starts in; vemx sends no cmd_vel; the goal Nav2 aborted is blacklisted (no goal near it
#     follows); a replan cancels the running goal; the report counts the goals and names the robot;
#  2. the endpoints as a graph tool sees them: the action client's services, topics, types and QoS as
#     rclcpp_action's, each service's request writer and reply reader with one clientid; vemx's view on
#     vemx/map, and no vemx writer on /map or cmd_vel;
#  3. false on vemx/explore/resume pauses the trial (its goal cancelled, the robot still), true resumes it;
#     the report records the pause;
#  4. SIGTERM of the server mid-goal cancels the goal; SIGKILL leaves it to Nav2, which drives it to its end.
# Usage: nav2_server_test.sh VEMX_SERVER VEMX VEMX_SIM CMD_VEL_PROBE DDS_GRAPH RESUME_PUB REPORT_SCHEMA
set -u
server_bin=$1 cli=$2 sim=$3 probe=$4 graph=$5 resume=$6 schema=$7
. "$(dirname "$0")/../support/cli_test_lib.sh"
. "$(dirname "$0")/../support/ros2_test_lib.sh"
# A domain of its own, from its process id, so that two suites running at once (two checkouts) do not meet.
domain=$((160 + $$ % 60))

start_emulator() {  # start_emulator LOG_NAME [OPTION...]
  "$sim" ros2 --world eight_rooms --seed 2 --pose 6.5,2.5,0 --rate 4 --domain "$domain" --nav2 --slam "${@:2}" \
    >"$work/emulator_$1.json" 2>"$work/emulator_$1.log" &
  emulator_pid=$!
  bg_pids+=("$emulator_pid")
}
stop_emulator() {
  kill -TERM "$emulator_pid"
  wait "$emulator_pid" 2>/dev/null
}
"$sim" rooms --world eight_rooms --out "$work/rooms.yaml" >/dev/null
nav2_trial=(trial start --robot ros2 --domain "$domain" --rooms "$work/rooms.yaml" --condition frontier --seed 2
  --set robot.use_sim_time=true --set robot.drive=nav2 --set robot.map_source=topic)

# --- 1 and 2: a trial through Nav2 on the SLAM map; the graph ------------------------------------------
start_emulator 1 --nav2-abort 1
start_server --robots sim,ros2
"$probe" "$domain" >"$work/cmd_vel.txt" &
bg_pids+=("$!")
expect "a 3-minute trial through Nav2 starts" 0 "trial t000001 started" -- vemx "${nav2_trial[@]}" --minutes 3
wait_state t000001 running 20 || fail "t000001 never ran: $(tail -3 "$work/server.log")"
"$graph" "$domain" 4 >"$work/graph.jsonl"
wait_state t000001 finished 120 || fail "t000001 did not finish: $(tail -5 "$work/server.log")"
vemx report t000001 --png "$work/report" >/dev/null || fail "no report for t000001"
stop_emulator
[ -s "$work/cmd_vel.txt" ] && fail "vemx sent cmd_vel in nav2 mode: $(head -2 "$work/cmd_vel.txt")"
/usr/bin/python3 - "$work/report/report.json" "$schema" "$work/emulator_1.json" "$work/emulator_1.log" <<'PY' || fail "the Nav2 trial"
import json, re, sys
import jsonschema
report = json.load(open(sys.argv[1]))
jsonschema.validate(report, json.load(open(sys.argv[2])))
emulator = json.load(open(sys.argv[3]))
log = open(sys.argv[4]).read()
s, robot, nav = report["summary"], report["robot"], report["navigation"]
problems = []
def check(ok, what):
    if not ok: problems.append(what)
check(s["end_reason"] == "time_limit", f"end_reason {s['end_reason']}")
check(s["coverage_m2"] > 40, f"coverage {s['coverage_m2']} m2: the building was not mapped")
check(s["path_length_m"] > 8, f"path {s['path_length_m']} m")
rooms = {r["id"]: r for r in report["rooms"]}
check("east_north" in rooms and rooms["east_north"]["explored"], f"east_north, where the robot starts, not explored: {report['rooms']}")
d = robot["details"]
check(d["drive"] == "nav2" and d["nav2_action"] == "/navigate_to_pose" and d["map_source"] == "topic" and "cmd_vel" not in d, str(d))
check(d["pose_frame"] == "map", f"the pose is in {d['pose_frame']}, not SLAM's map frame")
topics = {t["name"]: t for t in robot["topics"]}
check("/cmd_vel" not in topics, "cmd_vel among the topics vemx spoke")
check(topics.get("/map", {}).get("messages", 0) >= 100, f"the SLAM map heard {topics.get('/map')} times: once a second for 3 minutes is 180")
for name in ("send_goal", "get_result", "cancel_goal", "feedback", "status"):
    check(f"/navigate_to_pose/_action/{name}" in topics, f"/navigate_to_pose/_action/{name} not among the topics: {sorted(topics)}")
check(robot["rejected"] == {}, str(robot["rejected"]))
check(nav["drive"] == "navigator", str(nav))
check(nav["goals_sent"] >= 3, f"{nav['goals_sent']} goals sent")
check(nav["aborted"] == 1, f"aborted {nav['aborted']}: the emulator aborted the first goal on purpose")
check(nav["cancels_sent"] >= 1 and nav["canceled"] >= 1, f"no replan cancelled a running goal: {nav}")
check(nav["first_feedback_s"] is not None and nav["first_feedback_s"] < 1.0, f"first feedback after {nav['first_feedback_s']} s")
e = emulator["nav2"]
check(e["goals"] == nav["goals_sent"], f"the emulator heard {e['goals']} goals, vemx sent {nav['goals_sent']}")
check(e["aborted"] == 1 and e["canceled"] >= nav["canceled"], f"the emulator's counts {e}")
check(emulator["slam"]["odom_error_m"] > 0.005, f"odometry drifted {emulator['slam']['odom_error_m']} m: no drift for map -> odom to correct")
# The aborted goal is blacklisted: no goal of the next 120 s (exploration.blacklist_duration_s) within 0.5 m of it.
goals = [(g, float(x), float(y)) for g, x, y in re.findall(r"goal (\w+) accepted: \(([-\d.]+), ([-\d.]+)", log)]
aborted = re.findall(r"goal (\w+) aborted", log)
check(len(goals) >= 2 and aborted[:1] == [goals[0][0]], f"the first goal was not the one aborted: {goals[:2]}, {aborted}")
if goals:
    _, x0, y0 = goals[0]
    near = [(x, y) for _, x, y in goals[1:] if ((x - x0) ** 2 + (y - y0) ** 2) ** 0.5 < 0.5]
    check(not near, f"goals near the aborted one at ({x0}, {y0}): {near}")
if problems:
    print("\n".join(problems)); sys.exit(1)
print(f"ok   the Nav2 trial: {s['coverage_m2']:.0f} m2, {s['path_length_m']:.1f} m, rooms {[r['id'] for r in report['rooms']]}, "
      f"goals sent {nav['goals_sent']}, succeeded {nav['succeeded']}, aborted {nav['aborted']}, cancelled {nav['canceled']}, "
      f"first feedback {1000 * nav['first_feedback_s']:.1f} ms, odometry drift {emulator['slam']['odom_error_m']:.2f} m")
PY
/usr/bin/python3 - "$work/graph.jsonl" <<'PY' || fail "vemx's endpoints as a graph tool sees them"
import json, sys
seen = [json.loads(l) for l in open(sys.argv[1])]
problems = []
def check(ok, what):
    if not ok: problems.append(what)
def find(endpoint, topic):
    return [e for e in seen if e["endpoint"] == endpoint and e["topic"] == topic]
a = "navigate_to_pose/_action/"
ids = {}
for service, request, reply in (("send_goal", "nav2_msgs::action::dds_::NavigateToPose_SendGoal_Request_", "nav2_msgs::action::dds_::NavigateToPose_SendGoal_Response_"),
                                ("get_result", "nav2_msgs::action::dds_::NavigateToPose_GetResult_Request_", "nav2_msgs::action::dds_::NavigateToPose_GetResult_Response_"),
                                ("cancel_goal", "action_msgs::srv::dds_::CancelGoal_Request_", "action_msgs::srv::dds_::CancelGoal_Response_")):
    w, r = find("writer", f"rq/{a}{service}Request"), find("reader", f"rr/{a}{service}Reply")
    check(len(w) == 1 and len(r) == 1, f"{service}: {len(w)} request writers, {len(r)} reply readers")
    for e, t in ((w, request), (r, reply)):
        if e:
            check(e[0]["type"] == t and e[0]["reliable"] and not e[0]["transient_local"] and e[0]["history_depth"] == 10, f"{service}: {e[0]}")
    if w and r:
        check(w[0]["user_data"].startswith("clientid=") and w[0]["user_data"] == r[0]["user_data"], f"{service}: {w[0]['user_data']!r} / {r[0]['user_data']!r}")
        ids[service] = w[0]["user_data"]
check(len(set(ids.values())) == len(ids), f"the services share a clientid: {ids}")
for topic, t, transient, depth in (("feedback", "nav2_msgs::action::dds_::NavigateToPose_FeedbackMessage_", False, 10),
                                   ("status", "action_msgs::msg::dds_::GoalStatusArray_", True, 1)):
    r = find("reader", f"rt/{a}{topic}")
    check(len(r) == 1 and r[0]["type"] == t and r[0]["reliable"] and r[0]["transient_local"] == transient and r[0]["history_depth"] == depth, f"{topic}: {r}")
check(len(find("reader", "rt/map")) == 1 and find("reader", "rt/map")[0]["transient_local"], f"the SLAM map's reader: {find('reader', 'rt/map')}")
check(len(find("writer", "rt/map")) == 1, f"{len(find('writer', 'rt/map'))} writers of /map: vemx's view must not be one of them")
check(len(find("writer", "rt/vemx/map")) == 1, "vemx's view is not on vemx/map")
check(find("writer", "rt/cmd_vel") == [], "a writer of cmd_vel")
check(len(find("reader", "rt/vemx/explore/resume")) == 1, "no reader of vemx/explore/resume")
if problems:
    print("\n".join(problems)); sys.exit(1)
print(f"ok   the graph: {len(seen)} endpoints; vemx's action client as rclcpp_action's, clientids {sorted(ids.values())}")
PY

# --- 3: pause and resume from ROS ---------------------------------------------------------------------
start_emulator 3
expect "a 2-minute trial to pause" 0 "trial t000002 started" -- vemx "${nav2_trial[@]}" --minutes 2
wait_state t000002 running 20 || fail "t000002 never ran"
sleep 5
"$resume" "$domain" false || fail "no reader of vemx/explore/resume"
sleep 5
"$resume" "$domain" true || fail "no reader of vemx/explore/resume"
wait_state t000002 finished 60 || fail "t000002 did not finish"
vemx report t000002 --png "$work/report_2" >/dev/null || fail "no report for t000002"
stop_emulator
/usr/bin/python3 - "$work/report_2/report.json" "$work/emulator_3.json" <<'PY' || fail "the paused trial"
import json, sys
report = json.load(open(sys.argv[1]))
emulator = json.load(open(sys.argv[2]))
nav, series = report["navigation"], report["time_series"]
problems = []
def check(ok, what):
    if not ok: problems.append(what)
check(len(nav["pauses"]) == 1, f"pauses {nav['pauses']}")
if nav["pauses"]:
    p = nav["pauses"][0]
    check(12 <= p["end_s"] - p["start_s"] <= 28, f"a pause of {p['end_s'] - p['start_s']:.1f} s of robot time: 5 s of wall time at 4x is 20")
    still = [(t["x"], t["y"]) for t in series if p["start_s"] + 2 <= t["t_s"] <= p["end_s"]]
    spread = max(((x - still[0][0]) ** 2 + (y - still[0][1]) ** 2) ** 0.5 for x, y in still) if still else 0
    check(len(still) >= 8 and spread < 0.05, f"the robot moved {spread:.3f} m while paused ({len(still)} samples)")
    moved_after = [t for t in series if t["t_s"] > p["end_s"] + 5]
    check(moved_after and ((moved_after[-1]["x"] - still[-1][0]) ** 2 + (moved_after[-1]["y"] - still[-1][1]) ** 2) ** 0.5 > 0.2,
          "the robot did not move again after the resume")
check(nav["cancels_sent"] >= 1 and emulator["nav2"]["canceled"] >= 1, f"the pause cancelled no goal: {nav}, {emulator['nav2']}")
check(report["robot"]["rejected"].keys() <= {"status: a goal vemx never sent"}, str(report["robot"]["rejected"]))
if problems:
    print("\n".join(problems)); sys.exit(1)
p = nav["pauses"][0]
print(f"ok   paused from {p['start_s']:.1f} s to {p['end_s']:.1f} s of robot time, the robot still, then on again")
PY

# --- 4: the server stopped mid-goal: SIGTERM cancels it, SIGKILL leaves it to Nav2 -------------------------
for signal in TERM KILL; do
  start_emulator "$signal"
  [ "$signal" = KILL ] && start_server --robots sim,ros2
  expect "a trial to $signal the server under" 0 "started" -- vemx "${nav2_trial[@]}" --minutes 5
  for _ in $(seq 200); do grep -q "accepted" "$work/emulator_$signal.log" && break; sleep 0.1; done
  sleep 2
  kill "-$signal" "$server_pid"
  wait "$server_pid" 2>/dev/null
  server_pid=""
  last=$(sed -n 's/.*goal \([0-9a-f]*\) accepted.*/\1/p' "$work/emulator_$signal.log" | tail -1)
  [ -n "$last" ] || fail "no goal was running when the server got SIG$signal"
  ended=""
  for _ in $(seq 150); do  # up to 15 s of wall time, 60 s of robot time
    ended=$(sed -n "s/.*goal $last \(succeeded\|aborted\|canceled\)/\1/p" "$work/emulator_$signal.log" | tail -1)
    [ -n "$ended" ] && break
    sleep 0.1
  done
  if [ "$signal" = TERM ]; then
    [ "$ended" = canceled ] || fail "after SIGTERM the running goal $last was not cancelled (${ended:-still running})"
  else
    [ "$ended" = succeeded ] || [ "$ended" = aborted ] || fail "after SIGKILL the running goal $last did not run to its end (${ended:-still running})"
  fi
  [ -n "$ended" ] && echo "ok   SIG$signal of the server mid-goal: the goal $ended"
  stop_emulator
done

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
