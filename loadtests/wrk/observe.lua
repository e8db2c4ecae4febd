-- wrk script: every wrk thread posts observations with increasing steps to its own
-- session (ids from the SESSIONS environment variable, comma-separated), so that
-- the observation endpoint is measured the same way as GET /healthz.
--   SESSIONS=id1,id2,... wrk -t4 -c4 -d10s -s observe.lua http://127.0.0.1:PORT
local ids = {}
for id in string.gmatch(os.getenv("SESSIONS") or "", "[^,]+") do
  ids[#ids + 1] = id
end
local next_thread = 1

function setup(thread)
  thread:set("id", ids[next_thread])
  next_thread = next_thread + 1
end

local step = 0

function request()
  step = step + 1
  local body = string.format(
    '{"step":%d,"state":{"vehicles":[' ..
    '{"id":"av","role":"robot","lane":0,"x":%.3f,"v":20},' ..
    '{"id":"human","role":"human","lane":0,"x":%.3f,"v":20.5},' ..
    '{"id":"bg","role":"background","lane":1,"x":90,"v":24}]},' ..
    '"robot_action":0.1,"human_action":%.3f}',
    step, 150 + 2 * step, 100 + 2 * step, 0.3 - 0.1 * (step % 7))
  return wrk.format("POST", "/v1/sessions/" .. id .. "/observations",
    {["Content-Type"] = "application/json"}, body)
end

function response(status, headers, body)
  if status ~= 200 then
    io.stderr:write("status " .. status .. ": " .. body .. "\n")
  end
end
