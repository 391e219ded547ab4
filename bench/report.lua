-- wrk: one-sample agent reports with rising seq; each wrk thread is one vehicle.
-- wrk -t2 -c32 -d10s -s bench/report.lua http://127.0.0.1:PORT -- KEY1 KEY2
-- Prints one JSON line at the end (rates, latency percentiles, answers that were not 200).

local threads = {}
local counter = 0

function setup(thread)
  thread:set("id", counter)
  counter = counter + 1
  table.insert(threads, thread)
end

function init(args)
  key = args[id + 1] or args[1]
  math.randomseed(os.time() + id * 7919)
  boot = string.format("wrk%08x%02d", math.random(0, 0x7fffffff), id)
  seq = 0
  refused = 0
  headers = {["Authorization"] = "Bearer " .. key, ["Content-Type"] = "application/json"}
end

function request()
  seq = seq + 1
  local body = string.format(
    '{"boot_id":"%s","samples":[{"seq":%d,"t":"%s","lat":%.7f,"lon":%.7f,' ..
    '"heading":90,"speed":1.0,"battery":80,"state":"driving"}],"task_status":[]}',
    boot, seq, os.date("!%Y-%m-%dT%H:%M:%SZ"), 60.8707 + id * 1e-5, 10.6108 + (seq % 1000) * 1e-7)
  return wrk.format("POST", "/api/agent/v1/report", headers, body)
end

function response(status, headers, body)
  if status ~= 200 then
    refused = refused + 1
  end
end

function done(summary, latency, requests)
  local refused_total = 0
  for _, thread in ipairs(threads) do
    refused_total = refused_total + (thread:get("refused") or 0)
  end
  io.write(string.format(
    '{"requests": %d, "seconds": %.2f, "socket_errors": %d, "not_200": %d, ' ..
    '"p50_ms": %.1f, "p99_ms": %.1f, "max_ms": %.1f}\n',
    summary.requests, summary.duration / 1e6,
    summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout,
    refused_total, latency:percentile(50) / 1e3, latency:percentile(99) / 1e3, latency.max / 1e3))
end
