//! The Lua scripts of the Redis store: each one atomic step on one session, its
//! index entries included.
//!
//! Every script starts with [`PRELUDE`]: `now_ms()`, Redis' own clock (so that
//! replicas whose clocks differ agree on expiry), and `renew`, which extends a
//! session's expiry in its key, its event counter, the index and its tenant's
//! index.

use std::sync::LazyLock;

use redis::Script;

/// The functions every script may call. `renew` takes the session key as
/// `KEYS[1]`, the index as `KEYS[2]` and the session's event counter
/// (`coax:events:{id}:seq`) as `KEYS[3]`, the layout of the scripts that call it:
/// the counter lives as long as the session, whether or not it has events.
const PRELUDE: &str = r"
local function now_ms()
  local t = redis.call('TIME')
  return tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
end
local function renew(ttl, id, tenant_prefix)
  redis.call('PEXPIRE', KEYS[1], ttl)
  redis.call('PEXPIRE', KEYS[3], ttl)
  local now = now_ms()
  redis.call('ZADD', KEYS[2], 'XX', now + tonumber(ttl), id)
  local tenant = redis.call('HGET', KEYS[1], 't')
  if tenant then
    redis.call('ZADD', tenant_prefix .. tenant, 'XX', now + tonumber(ttl), id)
  end
end
local function prune_tenant(tenant_key, created_key, now)
  local expired = redis.call('ZRANGEBYSCORE', tenant_key, '-inf', now)
  for i = 1, #expired, 500 do
    redis.call('ZREM', created_key, unpack(expired, i, math.min(i + 499, #expired)))
  end
  redis.call('ZREMRANGEBYSCORE', tenant_key, '-inf', now)
end
";

/// A script whose first line is `shebang` (Redis 7's flags) and whose body may
/// call the [`PRELUDE`].
fn script(shebang: &str, body: &str) -> Script {
    Script::new(&format!("{shebang}{PRELUDE}{body}"))
}

/// Creates a session unless a limit is reached. KEYS: session, index, the tenant's
/// index, the tenant's creation index. ARGV: config, state, ttl ms, limit, id,
/// tenant limit (0: none), tenant, creation time (ms since the Unix epoch), the
/// state's head (`h`, what a listing reads).
/// Returns `{live count after, 0}`, `{-1, 0}` when full, `{-2, 0}` when the id is
/// taken, `{-3, ms until the tenant's oldest session expires}` when the tenant is
/// at its limit.
pub(crate) static CREATE: LazyLock<Script> = LazyLock::new(|| {
    script(
        // A flagged script (Redis 7): refused whole, before it runs, while Redis
        // is out of memory, so that a create never half-writes.
        "#!lua",
        r"
local now = now_ms()
redis.call('ZREMRANGEBYSCORE', KEYS[2], '-inf', now)
local live = redis.call('ZCARD', KEYS[2])
if live >= tonumber(ARGV[4]) then return {-1, 0} end
prune_tenant(KEYS[3], KEYS[4], now)
local tenant_limit = tonumber(ARGV[6])
if tenant_limit > 0 and redis.call('ZCARD', KEYS[3]) >= tenant_limit then
  local oldest = redis.call('ZRANGE', KEYS[3], 0, 0, 'WITHSCORES')
  return {-3, math.max(0, tonumber(oldest[2]) - now)}
end
if redis.call('EXISTS', KEYS[1]) == 1 then return {-2, 0} end
redis.call('HSET', KEYS[1], 'v', 1, 'c', ARGV[1], 's', ARGV[2], 't', ARGV[7], 'h', ARGV[9])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
redis.call('ZADD', KEYS[2], now + tonumber(ARGV[3]), ARGV[5])
redis.call('ZADD', KEYS[3], now + tonumber(ARGV[3]), ARGV[5])
redis.call('ZADD', KEYS[4], ARGV[8], ARGV[5])
return {live + 1, 0}
",
    )
});

/// Reads a session and renews its expiry (in the index and its tenant's, and its
/// event counter's). KEYS: session, index, event counter. ARGV: ttl ms, id, `1` to include the configuration, the tenant
/// index prefix. Returns nil, or `[version, config or nil, state]`.
pub(crate) static LOAD: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Reads, and renews expiries, which takes no memory: allowed out of memory.
        "#!lua flags=allow-oom",
        r"
local r
if ARGV[3] == '1' then
  r = redis.call('HMGET', KEYS[1], 'v', 'c', 's')
else
  local vs = redis.call('HMGET', KEYS[1], 'v', 's')
  r = {vs[1], false, vs[2]}
end
if not r[1] then return false end
renew(ARGV[1], ARGV[2], ARGV[4])
return r
",
    )
});

/// Writes the state (and its head) if the version is still the one read. KEYS:
/// session, index, event counter. ARGV: expected version, state, ttl ms, id, the
/// tenant index prefix, the state's head. Returns 1 written, 0 conflict, -1 gone.
pub(crate) static COMPARE_AND_SET: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Refused whole while Redis is out of memory, like `CREATE`.
        "#!lua",
        r"
local v = redis.call('HGET', KEYS[1], 'v')
if not v then return -1 end
if v ~= ARGV[1] then return 0 end
redis.call('HINCRBY', KEYS[1], 'v', 1)
redis.call('HSET', KEYS[1], 's', ARGV[2], 'h', ARGV[6])
renew(ARGV[3], ARGV[4], ARGV[5])
return 1
",
    )
});

/// Deletes a session. KEYS: session, index. ARGV: id, the tenant index prefix, the
/// creation index prefix. Returns 1 deleted, 0 absent.
pub(crate) static DELETE: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Frees memory: allowed out of memory.
        "#!lua flags=allow-oom",
        r"
local tenant = redis.call('HGET', KEYS[1], 't')
if tenant then
  redis.call('ZREM', ARGV[2] .. tenant, ARGV[1])
  redis.call('ZREM', ARGV[3] .. tenant, ARGV[1])
end
local n = redis.call('DEL', KEYS[1])
redis.call('ZREM', KEYS[2], ARGV[1])
return n
",
    )
});

/// Prunes expired members of the index and counts the rest. KEYS: index.
pub(crate) static COUNT: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Prunes: allowed out of memory.
        "#!lua flags=allow-oom",
        r"
redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', now_ms())
return redis.call('ZCARD', KEYS[1])
",
    )
});

/// A page of one tenant's live sessions, newest first, renewing none. KEYS: the
/// tenant's creation index, the tenant's index. ARGV: the cursor's creation time
/// (`+inf` from the newest), the cursor's id (empty from the newest), how many, the
/// session key prefix. Returns `[[id, expiry ms, head of the state], ...]`, the head
/// being the state up to its belief (`codec::decode_summary`): the `h` field, so
/// that a page costs Redis the same whatever the beliefs' size. A record written
/// before `h` existed has none: its head is cut from `s` (read whole), until its
/// next write adds `h`.
pub(crate) static LIST: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Only prunes: allowed out of memory.
        "#!lua flags=allow-oom",
        r"
local function head_len(s)
  local format = string.byte(s, 1)
  local n = 1
  if format ~= 1 then n = 3 + string.byte(s, 2) + 256 * string.byte(s, 3) end
  if format >= 3 then n = n + 8 end
  return n + 8 + 1 + 24
end
local function head_of(key)
  local head = redis.call('HGET', key, 'h')
  if head then return head end
  local s = redis.call('HGET', key, 's')
  if not s then return false end
  return string.sub(s, 1, head_len(s))
end
local now = now_ms()
prune_tenant(KEYS[2], KEYS[1], now)
local max, cursor_id, want = ARGV[1], ARGV[2], tonumber(ARGV[3])
local out, stale, offset = {}, {}, 0
while #out < want do
  local batch = redis.call('ZREVRANGEBYSCORE', KEYS[1], max, '-inf', 'WITHSCORES', 'LIMIT', offset, 128)
  if #batch == 0 then break end
  for i = 1, #batch, 2 do
    local id, created = batch[i], batch[i + 1]
    -- Equal creation times sort by id, descending: skip up to the cursor's.
    local before = cursor_id ~= '' and tonumber(created) == tonumber(max) and id >= cursor_id
    if not before and #out < want then
      local key = ARGV[4] .. id
      local head = head_of(key)
      local ttl = redis.call('PTTL', key)
      if head and ttl > 0 then
        out[#out + 1] = {id, now + ttl, head}
      elseif not head then
        stale[#stale + 1] = id
      end
    end
  end
  offset = offset + 128
end
for _, id in ipairs(stale) do redis.call('ZREM', KEYS[1], id) end
return out
",
    )
});
