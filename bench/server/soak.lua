-- soak.lua — wrk's requests in `make soak`: the GET routes in turn (the mission list, a
-- mission, a run, health, metrics). bench_server passes the mission's and the run's ids.
local paths

function init(args)
  local mission, run = args[1] or "1", args[2] or "1"
  paths = { "/api/missions", "/api/missions/" .. mission, "/api/runs/" .. run, "/api/health", "/metrics" }
  n = 0
end

function request()
  n = n % #paths + 1
  return wrk.format("GET", paths[n])
end
