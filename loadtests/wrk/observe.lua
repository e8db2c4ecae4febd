-- wrk script: every wrk thread posts observations with increasing steps to its own
-- session (ids from the SESSIONS environment variable, comma-separated), so that
-- the observation endpoint is measured the same way as GET /healthz.
--   SESSIONS=id1,id2,... wrk -t4 -c4 -d10s -s observe.lua http://127.0.0.1:PORT
--
-- The generator shares the 2 cores with the server, so each request is cheap to
-- make: the bodies differ only in `step` and in one of 7 human actions, and are put
-- together from pieces made once. No `response` callback (it would make wrk parse
-- every answer in Lua); wrk counts non-2xx answers itself, and wrk.sh fails on any.
local ids = {}
for id in string.gmatch(os.getenv("SESSIONS") or "", "[^,]+") do
  ids[#ids + 1] = id
end
local next_thread = 1

function setup(thread)
  thread:set("id", ids[next_thread])
  next_thread = next_thread + 1
end

local head
local tails = {}
local step = 0

function init(args)
  head = "POST /v1/sessions/" .. id .. "/observations HTTP/1.1\r\n" ..
    "Host: " .. wrk.host .. ":" .. wrk.port .. "\r\n" ..
    "Content-Type: application/json\r\nContent-Length: "
  for k = 0, 6 do
    tails[k] = ',"state":{"vehicles":[' ..
      '{"id":"av","role":"robot","lane":0,"x":150,"v":20},' ..
      '{"id":"human","role":"human","lane":0,"x":100,"v":20.5},' ..
      '{"id":"bg","role":"background","lane":1,"x":90,"v":24}]},' ..
      '"robot_action":0.1,"human_action":' .. string.format("%.1f", 0.3 - 0.1 * k) .. '}'
  end
end

function request()
  step = step + 1
  local body = '{"step":' .. step .. tails[step % 7]
  return head .. #body .. "\r\n\r\n" .. body
end
