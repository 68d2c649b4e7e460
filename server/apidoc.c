/* SPDX-License-Identifier: MIT
 * apidoc.c — the OpenAPI 3.1 description of the routes' table (see apidoc.h): paths
 * and their parameters from the table, the component schemas from the text below
 * (parsed when the document is asked for, which is rare), the security schemes. */
#include "apidoc.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The answers' and bodies' schemas, as JSON text: the shapes api.c makes (Error is the
 * one every error has). */
static const char SCHEMAS[] = "{"
    "\"Error\":{\"type\":\"object\",\"properties\":{\"error\":{\"type\":\"object\","
    "\"properties\":{\"code\":{\"type\":\"string\"},\"message\":{\"type\":\"string\"},\"field\":{\"type\":\"string\"}},"
    "\"required\":[\"code\",\"message\",\"field\"],\"additionalProperties\":false}},\"required\":[\"error\"],"
    "\"additionalProperties\":false,\"description\":\"Every error: a code (EINVAL, ENOTFOUND, ESTATE,"
    " ERANGE, ENOMEM, EAUTH, EPERM, …), a message for people and the field (or header,"
    " or query parameter) at fault\"},"
    "\"Invalid\":{\"type\":\"object\",\"properties\":{\"error\":{\"type\":\"object\","
    "\"properties\":{\"code\":{\"type\":\"string\"},\"message\":{\"type\":\"string\"},\"field\":{\"type\":\"string\"}},"
    "\"required\":[\"code\",\"message\",\"field\"],\"additionalProperties\":false},\"errors\":{\"type\":\"array\","
    "\"items\":{\"type\":\"object\",\"properties\":{\"field\":{\"type\":\"string\"},\"message\":{\"type\":\"string\"}},"
    "\"required\":[\"field\",\"message\"],\"additionalProperties\":false}},\"truncated\":{\"type\":\"boolean\"}},"
    "\"required\":[\"error\"],\"additionalProperties\":false,"
    "\"description\":\"A document that does not validate: the first problem as error,"
    " every problem in errors\"},"
    "\"Health\":{\"type\":\"object\",\"properties\":{\"status\":{\"const\":\"ok\"},\"server\":{\"type\":\"string\"},"
    "\"uptime_s\":{\"type\":\"number\"},\"runs_active\":{\"type\":\"integer\"},\"runs_queued\":{\"type\":\"integer\"},"
    "\"ws_clients\":{\"type\":\"integer\"}},\"required\":[\"status\"],\"additionalProperties\":false},"
    "\"Config\":{\"type\":\"object\",\"properties\":{\"ws_port\":{\"type\":\"integer\"},\"ws_path\":{\"type\":\"string\"},"
    "\"ws_url\":{\"type\":[\"string\",\"null\"]},\"api\":{\"type\":\"string\"},\"tiles\":{\"type\":\"boolean\"},"
    "\"auth\":{\"enum\":[\"token\",\"none\"]},\"limits\":{\"type\":\"object\","
    "\"additionalProperties\":{\"type\":\"integer\"}}},\"required\":[\"ws_port\",\"auth\",\"limits\"],"
    "\"additionalProperties\":false},"
    "\"WhoAmI\":{\"type\":\"object\",\"properties\":{\"role\":{\"enum\":[\"viewer\",\"operator\",\"open\"]},"
    "\"name\":{\"type\":\"string\"},\"token_id\":{\"type\":\"integer\"},\"client\":{\"type\":\"string\"}},"
    "\"required\":[\"role\",\"client\"],\"additionalProperties\":false},"
    "\"VehicleList\":{\"type\":\"object\",\"properties\":{\"vehicles\":{\"type\":\"array\",\"items\":{\"type\":\"object\","
    "\"properties\":{\"name\":{\"type\":\"string\"},\"description\":{\"type\":\"string\"}},\"required\":[\"name\"],"
    "\"additionalProperties\":false}}},\"required\":[\"vehicles\"],\"additionalProperties\":false},"
    "\"Vehicle\":{\"type\":\"object\",\"properties\":{\"name\":{\"type\":\"string\"},"
    "\"description\":{\"type\":\"string\"},\"length_m\":{\"type\":\"number\"},\"diameter_m\":{\"type\":\"number\"},"
    "\"mass_kg\":{\"type\":\"number\"},\"weight_N\":{\"type\":\"number\"},\"buoyancy_N\":{\"type\":\"number\"},"
    "\"M\":{\"type\":\"array\",\"items\":{\"type\":\"number\"},\"maxItems\":36},\"parameters\":{\"type\":\"integer\"},"
    "\"parameters_marked\":{\"type\":\"integer\"},\"limits\":{\"type\":\"object\","
    "\"properties\":{\"rudder_deg\":{\"type\":\"number\"},\"stern_deg\":{\"type\":\"number\"},"
    "\"rpm\":{\"type\":\"number\"}},\"additionalProperties\":false}},\"required\":[\"name\"],"
    "\"additionalProperties\":false},"
    "\"Mission\":{\"type\":\"object\",\"description\":\"The mission document (README,"
    " engine/mission.c): areas as a GeoJSON FeatureCollection, transit hydrology, objects,"
    " requirements and fleet\",\"required\":[\"name\",\"origin\",\"launch\",\"areas\",\"transit_hydrology\","
    "\"objects\",\"requirements\",\"fleet\"],\"properties\":{\"name\":{\"type\":\"string\",\"minLength\":1,"
    "\"maxLength\":96},\"origin\":{\"type\":\"object\"},\"launch\":{\"type\":\"object\"},\"areas\":{\"type\":\"object\"},"
    "\"exclusions\":{\"type\":\"object\"},\"transit_hydrology\":{\"type\":\"object\"},\"objects\":{\"type\":\"object\"},"
    "\"requirements\":{\"type\":\"object\"},\"fleet\":{\"type\":\"object\","
    "\"properties\":{\"vehicle\":{\"type\":\"string\"},\"count\":{\"type\":\"integer\",\"minimum\":1,"
    "\"maximum\":16}}}}},"
    "\"MissionSaved\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"name\":{\"type\":\"string\"},\"revision\":{\"type\":\"integer\",\"minimum\":1}},\"required\":[\"id\",\"name\","
    "\"revision\"],\"additionalProperties\":false},"
    "\"MissionWithDocument\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"name\":{\"type\":\"string\"},\"revision\":{\"type\":\"integer\",\"minimum\":1},"
    "\"current_revision\":{\"type\":\"integer\",\"minimum\":1},\"created_at\":{\"type\":\"string\","
    "\"format\":\"date-time\"},\"updated_at\":{\"type\":\"string\",\"format\":\"date-time\"},"
    "\"document\":{\"$ref\":\"#/components/schemas/Mission\"}},\"required\":[\"id\",\"name\",\"revision\","
    "\"document\"],\"additionalProperties\":false},"
    "\"MissionList\":{\"type\":\"object\",\"properties\":{\"missions\":{\"type\":\"array\",\"items\":{\"type\":\"object\","
    "\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},\"name\":{\"type\":\"string\"},"
    "\"revision\":{\"type\":\"integer\",\"minimum\":1},\"created_at\":{\"type\":\"string\",\"format\":\"date-time\"},"
    "\"updated_at\":{\"type\":\"string\",\"format\":\"date-time\"}}},\"maxItems\":1000},\"total\":{\"type\":\"integer\","
    "\"minimum\":0},\"offset\":{\"type\":\"integer\",\"minimum\":0},\"limit\":{\"type\":\"integer\",\"minimum\":1,"
    "\"maximum\":1000}},\"required\":[\"missions\",\"total\",\"offset\",\"limit\"],\"additionalProperties\":false},"
    "\"RevisionList\":{\"type\":\"object\",\"properties\":{\"revisions\":{\"type\":\"array\","
    "\"items\":{\"type\":\"object\"},\"maxItems\":1000},\"total\":{\"type\":\"integer\",\"minimum\":0},"
    "\"offset\":{\"type\":\"integer\",\"minimum\":0},\"limit\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":1000}},"
    "\"required\":[\"revisions\",\"total\",\"offset\",\"limit\"],\"additionalProperties\":false},"
    "\"PlanList\":{\"type\":\"object\",\"properties\":{\"plans\":{\"type\":\"array\",\"items\":{\"type\":\"object\"},"
    "\"maxItems\":1000},\"total\":{\"type\":\"integer\",\"minimum\":0},\"offset\":{\"type\":\"integer\",\"minimum\":0},"
    "\"limit\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":1000}},\"required\":[\"plans\",\"total\",\"offset\","
    "\"limit\"],\"additionalProperties\":false},"
    "\"RunList\":{\"type\":\"object\",\"properties\":{\"runs\":{\"type\":\"array\",\"items\":{\"type\":\"object\"},"
    "\"maxItems\":1000},\"total\":{\"type\":\"integer\",\"minimum\":0},\"offset\":{\"type\":\"integer\",\"minimum\":0},"
    "\"limit\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":1000}},\"required\":[\"runs\",\"total\",\"offset\","
    "\"limit\"],\"additionalProperties\":false},"
    "\"RehearsalList\":{\"type\":\"object\",\"properties\":{\"rehearsals\":{\"type\":\"array\",\"items\":{\"t"
    "ype\":\"object\"},\"maxItems\":1000},\"total\":{\"type\":\"integer\",\"minimum\":0},\"offset\":{\"type\""
    ":\"integer\",\"minimum\":0},\"limit\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":1000}},\"required"
    "\":[\"rehearsals\",\"total\",\"offset\",\"limit\"],\"additionalProperties\":false},"
    "\"RehearsalRequest\":{\"type\":\"object\",\"properties\":{\"runs\":{\"type\":\"integer\",\"minimum\":1,"
    "\"maximum\":10000,\"description\":\"seeds to fly\"},\"first_seed\":{\"type\":\"integer\",\"minimum\":0,\""
    "description\":\"default 1\"},\"faults\":{\"oneOf\":[{\"type\":\"string\",\"maxLength\":1024},{\"type\":"
    "\"array\",\"items\":{\"$ref\":\"#/components/schemas/Fault\"},\"maxItems\":32},{\"type\":\"null\"}]}},\"r"
    "equired\":[\"runs\"],\"additionalProperties\":false},"
    "\"SeedResult\":{\"type\":\"object\",\"description\":\"One seed's figures (engine/rehearse.h); NaN as nul"
    "l\",\"properties\":{\"seed\":{\"type\":\"integer\",\"minimum\":0},\"finished\":{\"enum\":[0,1]},\"energy"
    "_wh\":{\"type\":\"array\",\"items\":{\"type\":[\"number\",\"null\"]},\"minItems\":1,\"maxItems\":16}},\""
    "required\":[\"seed\",\"finished\",\"energy_wh\"]},"
    "\"RehearsalImport\":{\"type\":\"object\",\"description\":\"What `shoal montecarlo --json-runs FILE` writ"
    "es\",\"properties\":{\"mission\":{\"type\":\"string\"},\"first_seed\":{\"type\":\"integer\",\"minimum\":"
    "0},\"faults\":{\"type\":[\"string\",\"null\"],\"maxLength\":1024},\"runs\":{\"type\":\"array\",\"items\""
    ":{\"$ref\":\"#/components/schemas/SeedResult\"},\"minItems\":1,\"maxItems\":10000}},\"required\":[\"firs"
    "t_seed\",\"runs\"],\"additionalProperties\":false},"
    "\"Rehearsal\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},\"plan_id"
    "\":{\"type\":\"integer\",\"minimum\":1},\"mission_id\":{\"type\":\"integer\",\"minimum\":1},\"runs\":{\""
    "type\":\"integer\",\"minimum\":1},\"first_seed\":{\"type\":\"integer\",\"minimum\":0},\"where\":{\"enum"
    "\":[\"threads\",\"mpi\",\"import\"]},\"state\":{\"enum\":[\"queued\",\"running\",\"stopped\",\"finished\""
    ",\"failed\",\"interrupted\"]},\"done\":{\"type\":\"integer\",\"minimum\":0,\"description\":\"seeds flown"
    " and stored\"},\"eta_s\":{\"type\":[\"number\",\"null\"],\"description\":\"wall seconds to go, while run"
    "ning on the server's threads\"},\"created_at\":{\"type\":\"string\",\"format\":\"date-time\"},\"started_"
    "at\":{\"type\":[\"string\",\"null\"],\"format\":\"date-time\"},\"ended_at\":{\"type\":[\"string\",\"null"
    "\"],\"format\":\"date-time\"},\"faults\":{\"type\":[\"string\",\"null\"]},\"error\":{\"type\":[\"string"
    "\",\"null\"]},\"summary\":{\"type\":[\"object\",\"null\"],\"description\":\"shoal montecarlo's summary, o"
    "nce finished\",\"properties\":{\"runs\":{\"type\":\"integer\"},\"finished\":{\"type\":\"integer\"},\"col"
    "lisions\":{\"type\":\"integer\"},\"pod_measured\":{\"type\":[\"number\",\"null\"]},\"pod_expected\":{\"t"
    "ype\":[\"number\",\"null\"]},\"pod_z\":{\"type\":[\"number\",\"null\"]},\"duration_s\":{\"type\":[\"obje"
    "ct\",\"null\"],\"properties\":{\"mean\":{\"type\":\"number\"},\"p5\":{\"type\":\"number\"},\"p95\":{\"ty"
    "pe\":\"number\"},\"min\":{\"type\":\"number\"},\"max\":{\"type\":\"number\"}}},\"pod_achieved\":{\"type"
    "\":[\"object\",\"null\"],\"properties\":{\"mean\":{\"type\":\"number\"},\"p5\":{\"type\":\"number\"},\"p9"
    "5\":{\"type\":\"number\"},\"min\":{\"type\":\"number\"},\"max\":{\"type\":\"number\"}}},\"energy_wh_max"
    "\":{\"type\":[\"object\",\"null\"],\"properties\":{\"mean\":{\"type\":\"number\"},\"p5\":{\"type\":\"numb"
    "er\"},\"p95\":{\"type\":\"number\"},\"min\":{\"type\":\"number\"},\"max\":{\"type\":\"number\"}}},\"nav_"
    "error_max_m\":{\"type\":[\"object\",\"null\"],\"properties\":{\"mean\":{\"type\":\"number\"},\"p5\":{\"t"
    "ype\":\"number\"},\"p95\":{\"type\":\"number\"},\"min\":{\"type\":\"number\"},\"max\":{\"type\":\"number"
    "\"}}}}},\"ws\":{\"type\":\"object\",\"properties\":{\"port\":{\"type\":\"integer\"},\"subscribe\":{\"typ"
    "e\":\"object\",\"properties\":{\"type\":{\"const\":\"subscribe\"},\"rehearsal\":{\"type\":\"integer\",\""
    "minimum\":1}},\"additionalProperties\":false}},\"additionalProperties\":false}},\"required\":[\"id\",\"p"
    "lan_id\",\"runs\",\"first_seed\",\"where\",\"state\",\"done\"],\"additionalProperties\":false},"
    "\"RehearsalRuns\":{\"type\":\"object\",\"properties\":{\"rehearsal\":{\"type\":\"integer\",\"minimum\":1"
    "},\"offset\":{\"type\":\"integer\",\"minimum\":0},\"results\":{\"type\":\"array\",\"items\":{\"$ref\":\""
    "#/components/schemas/SeedResult\"},\"maxItems\":10000}},\"required\":[\"rehearsal\",\"offset\",\"results"
    "\"],\"additionalProperties\":false},"
    "\"Deleted\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"deleted\":{\"const\":true}},\"required\":[\"id\",\"deleted\"],\"additionalProperties\":false},"
    "\"PlanSummary\":{\"type\":\"object\",\"description\":\"The planners' figures (feasible, duration,"
    " distances, per vehicle)\",\"properties\":{\"feasible\":{\"type\":\"boolean\"}}},"
    "\"PlanCreated\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"mission_id\":{\"type\":\"integer\",\"minimum\":1},\"revision\":{\"type\":\"integer\",\"minimum\":1},"
    "\"summary\":{\"$ref\":\"#/components/schemas/PlanSummary\"}},\"required\":[\"id\",\"mission_id\",\"revision\","
    "\"summary\"],\"additionalProperties\":false},"
    "\"Plan\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"mission_id\":{\"type\":\"integer\",\"minimum\":1},\"revision\":{\"type\":\"integer\",\"minimum\":1},"
    "\"created_at\":{\"type\":\"string\",\"format\":\"date-time\"},\"plan\":{\"type\":\"object\","
    "\"description\":\"legs per vehicle, the summary and the mission it was made from\"}},"
    "\"required\":[\"id\",\"mission_id\",\"revision\",\"plan\"],\"additionalProperties\":false},"
    "\"Fault\":{\"oneOf\":[{\"type\":\"string\",\"pattern\":\"^(thruster|comms|nav|battery):[0-9]+@[0-9.eE+]+$\","
    "\"description\":\"KIND:VEHICLE@T_S\"},{\"type\":\"object\",\"properties\":{\"kind\":{\"enum\":[\"thruster\","
    "\"comms\",\"nav\",\"battery\"]},\"vehicle\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":16},"
    "\"t_s\":{\"type\":\"number\",\"minimum\":0,\"maximum\":10000000.0}},\"required\":[\"kind\",\"vehicle\",\"t_s\"],"
    "\"additionalProperties\":false}]},"
    "\"RunRequest\":{\"type\":\"object\",\"properties\":{\"seed\":{\"type\":\"integer\",\"minimum\":0},"
    "\"time_scale\":{\"type\":\"number\",\"minimum\":0,\"maximum\":1000000.0,"
    "\"description\":\"simulated s per wall s; 0: as fast as it goes\"},\"rate_hz\":{\"type\":\"number\","
    "\"exclusiveMinimum\":0,\"maximum\":100},\"faults\":{\"oneOf\":[{\"type\":\"string\",\"maxLength\":1024,"
    "\"description\":\"the CLI's KIND:VEHICLE@T_S,… (KIND thruster|comms|nav|battery, VEHICLE 1-based)\","
    "\"examples\":[\"thruster:2@1800,comms:1@600\"]},{\"type\":\"array\","
    "\"items\":{\"$ref\":\"#/components/schemas/Fault\"},\"maxItems\":32},{\"type\":\"null\"}]}},"
    "\"additionalProperties\":false},"
    "\"RunCreated\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"plan_id\":{\"type\":\"integer\",\"minimum\":1},\"state\":{\"const\":\"queued\"},\"seed\":{\"type\":\"integer\"},"
    "\"time_scale\":{\"type\":\"number\"},\"rate_hz\":{\"type\":\"number\"},\"ws\":{\"type\":\"object\","
    "\"properties\":{\"port\":{\"type\":\"integer\"},\"subscribe\":{\"type\":\"object\","
    "\"properties\":{\"type\":{\"const\":\"subscribe\"},\"run\":{\"type\":\"integer\",\"minimum\":1}},"
    "\"additionalProperties\":false}},\"additionalProperties\":false}},\"required\":[\"id\",\"plan_id\","
    "\"state\"],\"additionalProperties\":false},"
    "\"Run\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"plan_id\":{\"type\":\"integer\",\"minimum\":1},\"mission_id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"seed\":{\"type\":\"integer\"},\"time_scale\":{\"type\":\"number\"},\"rate_hz\":{\"type\":\"number\"},"
    "\"state\":{\"enum\":[\"queued\",\"running\",\"paused\",\"stopped\",\"finished\",\"failed\",\"interrupted\"]},"
    "\"created_at\":{\"type\":\"string\",\"format\":\"date-time\"},\"started_at\":{\"type\":[\"string\",\"null\"],"
    "\"format\":\"date-time\"},\"ended_at\":{\"type\":[\"string\",\"null\"],\"format\":\"date-time\"},"
    "\"faults\":{\"type\":[\"string\",\"null\"]},\"error\":{\"type\":[\"string\",\"null\"]},"
    "\"summary\":{\"type\":[\"object\",\"null\"]},\"t_s\":{\"type\":\"number\"},\"planned_s\":{\"type\":\"number\"}},"
    "\"required\":[\"id\",\"plan_id\",\"state\"],\"additionalProperties\":false},"
    "\"Requested\":{\"type\":\"object\",\"properties\":{\"id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"requested\":{\"enum\":[\"pause\",\"resume\",\"stop\"]}},\"required\":[\"id\",\"requested\"],"
    "\"additionalProperties\":false},"
    "\"Gains\":{\"type\":\"object\",\"description\":\"Autopilot gains by loop,"
    " in the vehicle files' units; absent or null: unchanged\","
    "\"properties\":{\"heading\":{\"type\":\"object\",\"properties\":{\"kp\":{\"type\":\"number\"},"
    "\"ki\":{\"type\":\"number\"},\"kd\":{\"type\":\"number\"}},\"additionalProperties\":false},"
    "\"pitch\":{\"type\":\"object\",\"properties\":{\"kp\":{\"type\":\"number\"},\"ki\":{\"type\":\"number\"},"
    "\"kd\":{\"type\":\"number\"}},\"additionalProperties\":false},\"depth\":{\"type\":\"object\","
    "\"properties\":{\"kp\":{\"type\":\"number\"},\"ki\":{\"type\":\"number\"},\"kd\":{\"type\":\"number\"}},"
    "\"additionalProperties\":false},\"speed\":{\"type\":\"object\",\"properties\":{\"kp\":{\"type\":\"number\"},"
    "\"ki\":{\"type\":\"number\"}},\"additionalProperties\":false}},\"additionalProperties\":false},"
    "\"Command\":{\"type\":\"object\",\"required\":[\"command\"],"
    "\"description\":\"vehicle is 1-based (1 is the leader), required from return on\","
    "\"properties\":{\"command\":{\"enum\":[\"abort\",\"hold\",\"resume\",\"return\",\"gains\",\"teleop\",\"auto\","
    "\"waypoints\"]},\"vehicle\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":16},"
    "\"gains\":{\"$ref\":\"#/components/schemas/Gains\"},\"rudder_deg\":{\"type\":\"number\"},"
    "\"stern_deg\":{\"type\":\"number\"},\"rpm\":{\"type\":\"number\"},\"waypoints\":{\"type\":\"array\",\"minItems\":1,"
    "\"maxItems\":64,\"items\":{\"type\":\"object\",\"properties\":{\"lon\":{\"type\":\"number\",\"minimum\":-180,"
    "\"maximum\":180},\"lat\":{\"type\":\"number\",\"minimum\":-90,\"maximum\":90},\"depth_m\":{\"type\":\"number\","
    "\"minimum\":0}},\"required\":[\"lon\",\"lat\",\"depth_m\"],\"additionalProperties\":false}}},"
    "\"additionalProperties\":false},"
    "\"CommandAccepted\":{\"type\":\"object\",\"properties\":{\"run\":{\"type\":\"integer\",\"minimum\":1},"
    "\"command\":{\"type\":\"string\"},\"vehicle\":{\"type\":\"integer\"}},\"required\":[\"run\",\"command\"],"
    "\"additionalProperties\":false},"
    "\"LiveFaults\":{\"type\":\"object\",\"properties\":{\"faults\":{\"oneOf\":[{\"type\":\"string\",\"maxLength\":1024,"
    "\"description\":\"KIND:VEHICLE,…: now\",\"examples\":[\"thruster:2,comms:1\"]},{\"type\":\"array\","
    "\"items\":{\"oneOf\":[{\"type\":\"string\",\"pattern\":\"^(thruster|comms|nav|battery):[0-9]+$\"},"
    "{\"type\":\"object\",\"properties\":{\"kind\":{\"enum\":[\"thruster\",\"comms\",\"nav\",\"battery\"]},"
    "\"vehicle\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":16}},\"required\":[\"kind\",\"vehicle\"],"
    "\"additionalProperties\":false}]},\"maxItems\":32}]}},\"required\":[\"faults\"],"
    "\"additionalProperties\":false},"
    "\"FaultsInjected\":{\"type\":\"object\",\"properties\":{\"run\":{\"type\":\"integer\",\"minimum\":1},"
    "\"injected\":{\"type\":\"array\",\"items\":{\"type\":\"object\",\"properties\":{\"kind\":{\"type\":\"string\"},"
    "\"vehicle\":{\"type\":\"integer\"}},\"required\":[\"kind\",\"vehicle\"],\"additionalProperties\":false},"
    "\"maxItems\":32}},\"required\":[\"run\",\"injected\"],\"additionalProperties\":false},"
    "\"VehicleGains\":{\"type\":\"object\",\"properties\":{\"run\":{\"type\":\"integer\",\"minimum\":1},"
    "\"vehicle\":{\"type\":\"integer\"},\"gains\":{\"$ref\":\"#/components/schemas/Gains\"}},\"required\":[\"run\","
    "\"vehicle\",\"gains\"],\"additionalProperties\":false},"
    "\"Events\":{\"type\":\"array\",\"items\":{\"type\":\"object\",\"properties\":{\"seq\":{\"type\":\"integer\"},"
    "\"t_s\":{\"type\":\"number\"},\"kind\":{\"type\":\"string\"},\"vehicle\":{\"type\":\"integer\"},"
    "\"body\":{\"type\":\"object\"}}},\"maxItems\":1000},"
    "\"Telemetry\":{\"type\":\"array\",\"items\":{\"type\":\"object\",\"properties\":{\"t_s\":{\"type\":\"number\"},"
    "\"vehicle\":{},\"body\":{\"type\":\"object\"}}},\"maxItems\":1000},"
    "\"Contacts\":{\"type\":\"array\",\"items\":{\"type\":\"object\",\"properties\":{\"t_s\":{\"type\":\"number\"},"
    "\"vehicle\":{\"type\":\"integer\"},\"lon\":{\"type\":\"number\"},\"lat\":{\"type\":\"number\"},\"object\":{},"
    "\"documented\":{\"type\":\"boolean\"}}},\"maxItems\":1000},"
    "\"RunGaps\":{\"type\":\"object\",\"description\":\"engine/gaps.h: a GeoJSON FeatureCollection whose"
    " features are mission areas (name, priority, hydrology), with the figures beside them\","
    "\"properties\":{\"type\":{\"const\":\"FeatureCollection\"},\"features\":{\"type\":\"array\"},"
    "\"sources\":{\"type\":\"object\"},\"gaps\":{\"type\":\"array\"},\"dropped\":{\"type\":\"object\"},"
    "\"min_area_m2\":{\"type\":\"number\"},\"truncated\":{\"type\":\"boolean\"}},\"required\":[\"type\","
    "\"features\",\"sources\"]},"
    "\"ReplanRequest\":{\"type\":\"object\",\"properties\":{\"name\":{\"type\":\"string\",\"minLength\":1,"
    "\"maxLength\":63}},\"additionalProperties\":false},"
    "\"ReplanCreated\":{\"type\":\"object\",\"properties\":{\"mission_id\":{\"type\":\"integer\",\"minimum\":1},"
    "\"plan_id\":{\"type\":\"integer\",\"minimum\":1},\"revision\":{\"type\":\"integer\",\"minimum\":1},"
    "\"summary\":{\"type\":\"object\"}},\"required\":[\"mission_id\",\"plan_id\",\"revision\",\"summary\"],"
    "\"additionalProperties\":false},"
    "\"RunSummary\":{\"type\":\"object\",\"properties\":{\"run\":{\"type\":\"integer\",\"minimum\":1},"
    "\"state\":{\"type\":\"string\"},\"final\":{\"type\":\"boolean\"},\"summary\":{\"type\":\"object\"}},"
    "\"required\":[\"run\",\"state\",\"final\",\"summary\"],\"additionalProperties\":false},"
    "\"RelayList\":{\"type\":\"object\",\"properties\":{\"relays\":{\"type\":\"array\",\"items\":{\"type\":\"object\","
    "\"properties\":{\"name\":{\"type\":\"string\"},\"created_at\":{\"type\":\"string\",\"format\":\"date-time\"},"
    "\"last_seen_at\":{\"type\":\"string\",\"format\":\"date-time\"},\"frames\":{\"type\":\"integer\"}}},"
    "\"maxItems\":1000}},\"required\":[\"relays\"],\"additionalProperties\":false},"
    "\"RelayFrame\":{\"type\":\"object\",\"properties\":{\"vehicle\":{\"type\":\"string\",\"maxLength\":32},"
    "\"t\":{\"type\":[\"number\",\"string\"]},\"lat\":{\"type\":\"number\",\"minimum\":-90,\"maximum\":90},"
    "\"lon\":{\"type\":\"number\",\"minimum\":-180,\"maximum\":180},\"depth_m\":{\"type\":\"number\"},"
    "\"altitude_m\":{\"type\":\"number\"},\"heading_deg\":{\"type\":\"number\"},\"speed_mps\":{\"type\":\"number\"},"
    "\"course_deg\":{\"type\":\"number\"}}},"
    "\"RelayFrames\":{\"oneOf\":[{\"$ref\":\"#/components/schemas/RelayFrame\"},{\"type\":\"object\","
    "\"properties\":{\"frames\":{\"type\":\"array\",\"items\":{\"$ref\":\"#/components/schemas/RelayFrame\"},"
    "\"maxItems\":10000}},\"required\":[\"frames\"],\"additionalProperties\":false}]},"
    "\"RelayAccepted\":{\"type\":\"object\",\"properties\":{\"relay\":{\"type\":\"string\"},"
    "\"accepted\":{\"type\":\"integer\"},\"sentences\":{\"type\":\"integer\"},\"skipped\":{\"type\":\"integer\"}},"
    "\"required\":[\"relay\",\"accepted\"],\"additionalProperties\":false},"
    "\"UploadRequest\":{\"type\":\"object\",\"properties\":{\"vehicle\":{\"type\":\"integer\",\"minimum\":1,"
    "\"description\":\"the plan's vehicle number (1 the leader)\"},\"target\":{\"type\":\"object\",\"properties\":"
    "{\"sysid\":{\"type\":\"integer\",\"minimum\":1,\"maximum\":255},\"compid\":{\"type\":\"integer\",\"minimum\":0,"
    "\"maximum\":255,\"default\":1}},\"required\":[\"sysid\"]},\"firmware\":{\"enum\":[\"ardusub\",\"generic\"]},"
    "\"fence\":{\"enum\":[\"areas\",\"none\"]}},\"required\":[\"vehicle\",\"target\"],\"additionalProperties\":false},"
    "\"UploadState\":{\"type\":\"object\",\"description\":\"200 accepted by the vehicle, 502 refused (result: its "
    "MAV_MISSION_RESULT) or no answer after the retries, 202 still going (events kind upload on the vehicle's relay "
    "stream)\",\"properties\":{\"upload\":{\"type\":\"integer\"},\"vehicle\":{\"type\":\"string\"},"
    "\"state\":{\"enum\":[\"running\",\"accepted\",\"failed\"]},\"phase\":{\"enum\":[\"mission\",\"fence\"]},"
    "\"sent\":{\"type\":\"integer\"},\"total\":{\"type\":\"integer\"},\"retries\":{\"type\":\"integer\"},"
    "\"result\":{\"type\":\"string\"},\"result_code\":{\"type\":\"integer\"},\"message\":{\"type\":\"string\"},"
    "\"plan\":{\"type\":\"integer\"},\"plan_vehicle\":{\"type\":\"integer\"},\"mission_items\":{\"type\":\"integer\"},"
    "\"fence_items\":{\"type\":\"integer\"}},\"required\":[\"upload\",\"vehicle\",\"state\",\"sent\",\"total\","
    "\"message\"]},"
    "\"Identification\":{\"type\":\"object\",\"description\":\"the fit's figures and its series,"
    " thinned to 2000 points\"},"
    "\"ImportedAreas\":{\"type\":\"object\",\"properties\":{\"areas\":{\"type\":\"object\","
    "\"description\":\"a GeoJSON FeatureCollection of area Features (Polygon; name, priority)\"},"
    "\"skipped\":{\"type\":\"array\",\"items\":{\"type\":\"object\",\"properties\":{\"feature\":{\"type\":\"string\"},"
    "\"name\":{\"type\":[\"string\",\"null\"]},\"reason\":{\"type\":\"string\"}},\"required\":[\"feature\",\"reason\"]}},"
    "\"skipped_more\":{\"type\":\"integer\",\"minimum\":0}},\"required\":[\"areas\",\"skipped\"]},"
    "\"OpenAPI\":{\"type\":\"object\",\"description\":\"this document\"}"

    "}";

static json_t *schema_ref(const char *name)
{
    char r[96];
    snprintf(r, sizeof r, "#/components/schemas/%s", name);
    return json_pack("{s:s}", "$ref", r);
}

static json_t *json_content(json_t *schema)
{
    return json_pack("{s:{s:o}}", "application/json", "schema", schema);
}

/* A path parameter by its name in the template. */
static json_t *path_param(const char *name)
{
    json_t *schema;
    const char *desc = NULL;
    if (!strcmp(name, "id")) {
        schema = json_pack("{s:s,s:i}", "type", "integer", "minimum", 1);
    } else if (!strcmp(name, "v")) {
        schema = json_pack("{s:s,s:i,s:i}", "type", "integer", "minimum", 1, "maximum", 16);
        desc = "the vehicle, 1-based (1 is the leader)";
    } else if (!strcmp(name, "name")) {
        schema = json_pack("{s:s,s:s,s:i}", "type", "string", "pattern", "^[A-Za-z0-9._-]+$", "maxLength", 96);
    } else if (!strcmp(name, "kind")) {
        schema = json_pack("{s:s,s:[s,s,s,s,s]}", "type", "string", "enum", "yaw", "pitch", "surge", "geometry", "validate");
    } else if (!strcmp(name, "y")) {
        schema = json_pack("{s:s,s:s}", "type", "string", "pattern", "^[0-9]{1,8}(\\.(png|jpg|pbf))?$");
        desc = "the tile's row, with or without an image suffix";
    } else { /* z, x */
        schema = json_pack("{s:s,s:i,s:i}", "type", "integer", "minimum", 0, "maximum", 99999999);
    }
    json_t *p = json_pack("{s:s,s:s,s:b,s:o}", "name", name, "in", "path", "required", 1, "schema", schema);
    if (desc)
        json_object_set_new(p, "description", json_string(desc));
    return p;
}

/* "name:T[:lo:hi]" (apidoc.h) as a query parameter. */
static json_t *query_param(const char *spec, size_t n)
{
    char buf[160];
    snprintf(buf, sizeof buf, "%.*s", (int)(n < sizeof buf ? n : sizeof buf - 1), spec);
    char *save = NULL;
    const char *name = strtok_r(buf, ":", &save), *type = strtok_r(NULL, ":", &save);
    const char *lo = strtok_r(NULL, ":", &save), *hi = strtok_r(NULL, ":", &save);
    json_t *schema = json_object();
    switch (type ? type[0] : 's') {
    case 'i':
    case 'n':
        json_object_set_new(schema, "type", json_string(type[0] == 'i' ? "integer" : "number"));
        if (lo)
            json_object_set_new(schema, "minimum", json_real(atof(lo)));
        if (hi)
            json_object_set_new(schema, "maximum", json_real(atof(hi)));
        break;
    case 'b':
        json_object_set_new(schema, "type", json_string("integer"));
        json_object_set_new(schema, "enum", json_pack("[i,i]", 0, 1));
        break;
    case 'e': {
        json_t *vals = json_array();
        char *s2 = NULL;
        for (char *v = lo ? strtok_r((char *)lo, "|", &s2) : NULL; v; v = strtok_r(NULL, "|", &s2))
            json_array_append_new(vals, json_string(v));
        json_object_set_new(schema, "type", json_string("string"));
        json_object_set_new(schema, "enum", vals);
        break;
    }
    default:
        json_object_set_new(schema, "type", json_string("string"));
        json_object_set_new(schema, "maxLength", json_integer(256));
    }
    /* whole numbers in the bounds print as integers */
    json_t *v;
    const char *k;
    json_object_foreach(schema, k, v)
    {
        if (json_is_real(v) && json_real_value(v) == (double)(json_int_t)json_real_value(v))
            json_object_set_new(schema, k, json_integer((json_int_t)json_real_value(v)));
    }
    return json_pack("{s:s,s:s,s:b,s:o}", "name", name ? name : "", "in", "query", "required", 0, "schema", schema);
}

static const char *reason(unsigned status)
{
    switch (status) {
    case 200: return "the answer";
    case 201: return "made (Location names it)";
    case 202: return "accepted: it takes effect in the run";
    case 304: return "not modified (If-None-Match named the current ETag)";
    case 400: return "a malformed argument or body";
    case 401: return "no token, or an unknown or revoked one (WWW-Authenticate)";
    case 403: return "a viewer's token for an operator's request";
    case 404: return "no such thing";
    case 405: return "not allowed on this path (Allow)";
    case 409: return "a state conflict (a revision that moved on, a run not flying)";
    case 413: return "a body or a value over its limit";
    case 415: return "the wrong Content-Type";
    case 422: return "does not validate: the field at fault is named";
    case 429: return "over a limit (Retry-After)";
    case 503: return "storage trouble or out of memory: worth a retry";
    default: return "an error";
    }
}

static json_t *error_response(unsigned status, int invalid)
{
    json_t *r = json_pack("{s:s,s:o}", "description", reason(status), "content",
                          json_content(schema_ref(invalid ? "Invalid" : "Error")));
    if (status == 429 || status == 401 || status == 405) {
        const char *h = status == 429 ? "Retry-After" : status == 401 ? "WWW-Authenticate" : "Allow";
        json_object_set_new(r, "headers",
                            json_pack("{s:{s:s,s:{s:s}}}", h, "description", status == 429 ? "whole seconds, at least 1" : h,
                                      "schema", "type", status == 429 ? "integer" : "string"));
    }
    return r;
}

static json_t *success_response(const api_route *r)
{
    const char *a = r->answer ? r->answer : "";
    json_t *content;
    if (!strcmp(a, "text"))
        content = json_pack("{s:{s:{s:s}}}", "text/plain; version=0.0.4; charset=utf-8", "schema", "type", "string");
    else if (!strcmp(a, "tile"))
        content = json_pack("{s:{s:{s:s,s:s}},s:{s:{s:s,s:s}},s:{s:{s:s,s:s}}}", "image/png", "schema", "type", "string",
                            "contentMediaType", "image/png", "image/jpeg", "schema", "type", "string", "contentMediaType",
                            "image/jpeg", "application/x-protobuf", "schema", "type", "string", "contentMediaType",
                            "application/x-protobuf");
    else if (!strcmp(a, "export"))
        content = json_pack("{s:{s:{s:s}},s:{s:{s:s}},s:{s:{s:s}},s:{s:{s:s,s:s}}}", "application/geo+json", "schema",
                            "type", "object", "application/vnd.google-earth.kml+xml", "schema", "type", "string",
                            "text/csv; charset=utf-8", "schema", "type", "string", "application/json", "schema", "type",
                            "object", "description", "format=qgc: a QGroundControl plan file");
    else if (!strcmp(a, "runexport"))
        content = json_pack("{s:{s:{s:s}},s:{s:{s:s}},s:{s:{s:s}},s:{s:{s:s}}}", "application/geo+json", "schema",
                            "type", "object", "application/vnd.google-earth.kml+xml", "schema", "type", "string",
                            "application/gpx+xml", "schema", "type", "string", "text/csv; charset=utf-8", "schema", "type",
                            "string");
    else
        content = json_content(schema_ref(a));
    json_t *resp = json_pack("{s:s,s:o}", "description", reason(r->ok), "content", content);
    if (r->ok == 201)
        json_object_set_new(resp, "headers",
                            json_pack("{s:{s:s,s:{s:s}}}", "Location", "description", "the new thing's path", "schema",
                                      "type", "string"));
    return resp;
}

static json_t *request_body(const char *body)
{
    json_t *content;
    if (!strcmp(body, "csv"))
        content = json_pack("{s:{s:{s:s,s:s}},s:{s:{s:s}}}", "text/csv", "schema", "type", "string", "description",
                            "the trial log: a header line of column names, then one line a sample", "text/plain",
                            "schema", "type", "string");
    else if (!strcmp(body, "areas"))
        content = json_pack("{s:{s:{s:s}},s:{s:{s:s}},s:{s:{s:s}}}", "application/geo+json", "schema", "type", "string",
                            "application/vnd.google-earth.kml+xml", "schema", "type", "string", "text/plain", "schema",
                            "type", "string");
    else if (!strcmp(body, "relay"))
        content = json_pack("{s:{s:o},s:{s:{s:s,s:s}}}", "application/json", "schema", schema_ref("RelayFrames"),
                            "text/plain", "schema", "type", "string", "description",
                            "NMEA 0183 lines with checksums: GGA RMC HDT VTG DPT DBT");
    else
        content = json_content(schema_ref(body));
    return json_pack("{s:b,s:o,s:s}", "required", 1, "content", content, "description", "at most 4 MiB");
}

json_t *apidoc_openapi(const api_route *routes, size_t n)
{
    json_t *paths = json_object();
    for (size_t i = 0; i < n; i++) {
        const api_route *r = &routes[i];
        json_t *p = json_object_get(paths, r->path);
        if (!p) {
            p = json_object();
            json_object_set_new(paths, r->path, p);
            /* the path's parameters, from its template */
            json_t *params = json_array();
            for (const char *c = strchr(r->path, '{'); c; c = strchr(c + 1, '{')) {
                char name[32];
                size_t len = strcspn(c + 1, "}");
                snprintf(name, sizeof name, "%.*s", (int)(len < sizeof name ? len : sizeof name - 1), c + 1);
                json_array_append_new(params, path_param(name));
            }
            if (json_array_size(params))
                json_object_set_new(p, "parameters", params);
            else
                json_decref(params);
        }
        char m[8], opid[96];
        snprintf(m, sizeof m, "%s", r->method);
        for (char *c = m; *c; c++)
            *c = (char)(*c - 'A' + 'a');
        /* an operationId from the method and the path's words: "get_api_missions_id" */
        int w = snprintf(opid, sizeof opid, "%s", m);
        for (const char *c = r->path; *c && w < (int)sizeof opid - 2; c++)
            if ((*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9'))
                opid[w++] = *c;
            else if (*c == '/' || *c == '.')
                opid[w++] = '_';
        opid[w] = '\0';
        json_t *op = json_pack("{s:s,s:s,s:s}", "summary", r->summary, "operationId", opid, "description", r->summary);
        json_t *params = json_array();
        for (const char *q = r->query; q && *q;) {
            size_t len = strcspn(q, ";");
            json_array_append_new(params, query_param(q, len));
            q += len + (q[len] == ';');
        }
        if (!strcmp(r->method, "PUT"))
            json_array_append_new(params, json_pack("{s:s,s:s,s:b,s:{s:s},s:s}", "name", "If-Match", "in", "header",
                                                    "required", 0, "schema", "type", "string", "description",
                                                    "the revision the change is made to (409 if it moved on)"));
        if (!strcmp(r->method, "GET") && (!strcmp(r->path, "/api/missions/{id}") || !strcmp(r->path, "/api/plans/{id}")))
            json_array_append_new(params, json_pack("{s:s,s:s,s:b,s:{s:s},s:s}", "name", "If-None-Match", "in", "header",
                                                    "required", 0, "schema", "type", "string", "description",
                                                    "an ETag of an earlier answer: 304 while it is still current"));
        if (json_array_size(params))
            json_object_set_new(op, "parameters", params);
        else
            json_decref(params);
        if (r->body)
            json_object_set_new(op, "requestBody", request_body(r->body));
        json_t *responses = json_object();
        char code[8];
        snprintf(code, sizeof code, "%u", r->ok);
        json_object_set_new(responses, code, success_response(r));
        if (!strcmp(r->method, "GET") && (!strcmp(r->path, "/api/missions/{id}") || !strcmp(r->path, "/api/plans/{id}")))
            json_object_set_new(responses, "304", json_pack("{s:s}", "description", reason(304)));
        unsigned std[] = {401, 403, 429, 503};
        for (const char *e = r->errors; e && *e;) {
            unsigned st = (unsigned)strtoul(e, (char **)&e, 10);
            while (*e == ' ')
                e++;
            snprintf(code, sizeof code, "%u", st);
            json_object_set_new(responses, code, error_response(st, st == 422 && r->body && strcmp(r->body, "csv")));
        }
        for (size_t k = 0; k < sizeof std / sizeof std[0]; k++) {
            if (r->need == 'P' && (std[k] == 401 || std[k] == 403))
                continue;
            if (std[k] == 403 && (r->need == 'V' || (!r->need && !strcmp(r->method, "GET"))))
                continue; /* a viewer may */
            snprintf(code, sizeof code, "%u", std[k]);
            if (!json_object_get(responses, code))
                json_object_set_new(responses, code, error_response(std[k], 0));
        }
        json_object_set_new(op, "responses", responses);
        /* the public routes need no token; the rest the document's default (below) */
        if (r->need == 'P')
            json_object_set_new(op, "security", json_array());
        json_object_set_new(p, m, op);
    }
    json_t *schemas = json_loads(SCHEMAS, 0, NULL);
    json_t *doc = json_pack(
        "{s:s,s:{s:s,s:s,s:s,s:{s:s,s:s}},s:[{s:s,s:s}],s:o}", "openapi", "3.1.0", "info", "title", "Shoal", "version",
        "1", "description",
        "Planning, simulating and monitoring underwater search missions. Errors are {\"error\": {\"code\", "
        "\"message\", \"field\"}}; bodies are JSON up to 4 MiB. Telemetry streams over a websocket on the port "
        "GET /api/config gives: send {\"type\":\"subscribe\",\"run\":ID} or {\"type\":\"subscribe\",\"relay\":NAME}; "
        "the server sends JSON objects of type hello, subscribed, frame, event, status, summary or error. A watcher "
        "that does not keep up loses its oldest frames (never events, status or summaries).",
        "license", "name", "MIT", "identifier", "MIT", "servers", "url", "/", "description",
        "the server that served this document (behind a proxy: the proxy's origin)", "paths", paths);
    json_object_set_new(
        doc, "components",
        json_pack("{s:o,s:{s:{s:s,s:s,s:s},s:{s:s,s:s,s:s,s:s}}}", "schemas", schemas ? schemas : json_object(),
                  "securitySchemes", "bearer", "type", "http", "scheme", "bearer", "description",
                  "an access token from `shoald token create`; not needed while the server holds none and listens on "
                  "loopback only",
                  "access_token", "type", "apiKey", "in", "query", "name", "access_token", "description",
                  "the same token where no header can be set (websocket handshakes, image and download links)"));
    json_object_set_new(doc, "security", json_pack("[{s:[]},{s:[]}]", "bearer", "access_token"));
    return doc;
}
