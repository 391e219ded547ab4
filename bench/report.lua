-- wrk: agent reports with rising seq, each key one vehicle, spread over the threads.
-- wrk -t2 -c32 -d10s -s bench/report.lua http://127.0.0.1:PORT -- PATH BATCH BOOT THREADS KEY...
-- PATH: where to post (the report route, or a yardstick's); BATCH: samples a report;
-- BOOT: the boot id's prefix (thread n sends BOOT..n, so the database can count them);
-- THREADS: wrk's -t (thread n takes keys n+1, n+1+THREADS, ...).
-- Prints one JSON line at the end: rates, latency percentiles, answers that were not 200.

local threads = {}
local counter = 0

function setup(thread)
  thread:set("id", counter)
  counter = counter + 1
  table.insert(threads, thread)
end

function init(args)
  path, batch = args[1], tonumber(args[2])
  boot = string.format("%s%02d", args[3], id)
  local every = tonumber(args[4])
  keys, seqs = {}, {}
  for n = 5 + id, #args, every do
    table.insert(keys, "Bearer " .. args[n])
    table.insert(seqs, 0)
  end
  turn, ok, refused = 0, 0, 0
end

local function samples(first, moment)
  local parts = {}
  for n = 0, batch - 1 do
    local seq = first + n
    parts[#parts + 1] = string.format(
      '{"seq":%d,"t":"%s","lat":%.7f,"lon":%.7f,"heading":90,"speed":1.0,' ..
      '"battery":80,"state":"driving"}',
      seq, moment, 60.8707 + id * 1e-5, 10.6108 + (seq % 10000) * 1e-7)
  end
  return table.concat(parts, ",")
end

function request()
  turn = turn % #keys + 1
  local first = seqs[turn] + 1
  seqs[turn] = seqs[turn] + batch
  local body = string.format('{"boot_id":"%s","samples":[%s],"task_status":[]}',
    boot, samples(first, os.date("!%Y-%m-%dT%H:%M:%SZ")))
  local headers = {["Authorization"] = keys[turn], ["Content-Type"] = "application/json"}
  return wrk.format("POST", path, headers, body)
end

function response(status, headers, body)
  if status == 200 then
    ok = ok + 1
  else
    refused = refused + 1
  end
end

function done(summary, latency, requests)
  local ok_total, refused_total = 0, 0
  for _, thread in ipairs(threads) do
    ok_total = ok_total + (thread:get("ok") or 0)
    refused_total = refused_total + (thread:get("refused") or 0)
  end
  io.write(string.format(
    '{"requests": %d, "seconds": %.2f, "socket_errors": %d, "ok": %d, "not_200": %d, ' ..
    '"p50_ms": %.1f, "p99_ms": %.1f, "max_ms": %.1f}\n',
    summary.requests, summary.duration / 1e6,
    summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout,
    ok_total, refused_total, latency:percentile(50) / 1e3, latency:percentile(99) / 1e3,
    latency.max / 1e3))
end
