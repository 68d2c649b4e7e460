#!/usr/bin/env bash
# The main job until shoald exists: a demo manoeuvre with each shipped vehicle, the ITTC
# turning circle and zig-zag, printed as the summaries `shoal sim --summary` gives.
set -euo pipefail
cd "$(dirname "$0")/.."
B=build/shoal
echo "== Shoal demo manoeuvres (engine/vehicles; RK4, dt 0.02 s) =="
echo
echo "-- remus100 (Prestero 2001), 1500 rpm, 4 deg rudder turning circle"
$B sim --vehicle remus100 --rpm 1500 --rudder-deg 4 --summary
echo
echo "-- remus100-pvs (Fossen's PVS), 1525 rpm, 15 deg rudder turning circle"
$B sim --vehicle remus100-pvs --rpm 1525 --rudder-deg 15 --summary
echo
echo "-- remus100-pvs, 1525 rpm, 15/15 zig-zag"
$B sim --vehicle remus100-pvs --rpm 1525 --zigzag 15/15 --summary
echo
echo "-- scanner (seed 000 class), motor loop at 1000 rpm, 8 deg rudder in a 0.3 m/s current and 1 m waves"
$B sim --vehicle scanner --rpm 1000 --rudder-deg 8 --current 0.3,45 --waves 1,6 --depth 10 --summary
echo
echo "-- seed 000 Fig. 2.12: a neighbour closes in by 5 m; the fuzzy agent restores 10 m"
$B scenario adhesion --controller fuzzy --summary
echo
echo "-- a leader and two followers (line abreast, 15 m) through a 90 deg turn"
$B scenario formation --controller fuzzy --summary
echo
echo "-- plan examples/missions/three-areas.json (two vehicles, three areas, a zone to route around)"
$B plan examples/missions/three-areas.json --out /tmp/shoal-demo-plan.json
python3 -c "import json; s=json.load(open('/tmp/shoal-demo-plan.json'))['summary']; print(json.dumps({k: s[k] for k in ('feasible', 'duration_s', 'coverage_length_m', 'transit_length_m', 'turns', 'energy_wh')}))" 2>/dev/null || head -c 400 /tmp/shoal-demo-plan.json
echo
echo "-- that plan flown by the group (6-DOF, acoustic net and buoy, side-scan, documentation), seed 1"
$B run /tmp/shoal-demo-plan.json --seed 1
echo
echo "-- the same with vehicle 2's thruster failing at 5 h: the leader takes over its lanes"
$B run /tmp/shoal-demo-plan.json --seed 1 --faults thruster:2@18000
echo
echo "Full runs as CSV: $B sim --vehicle scanner --rpm 1000 --rudder-deg 8 --csv run.csv"
echo "Group runs with telemetry and events: $B run PLAN.json --seed 1 --csv t.csv --events e.jsonl"
echo "Monte Carlo: $B montecarlo PLAN.json --runs 100"
