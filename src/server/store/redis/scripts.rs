//! The Lua scripts of the Redis store: each one atomic step on one session, its
//! index entries included.
//!
//! Every script starts with [`PRELUDE`]: `now_ms()`, Redis' own clock (so that
//! replicas whose clocks differ agree on expiry), and `renew`, which extends a
//! session's expiry in its key, the index and its tenant's index.

use std::sync::LazyLock;

use redis::Script;

/// The functions every script may call. `renew` takes the session key as
/// `KEYS[1]` and the index as `KEYS[2]`, the layout of every script here.
const PRELUDE: &str = r"
local function now_ms()
  local t = redis.call('TIME')
  return tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
end
local function renew(ttl, id, tenant_prefix)
  redis.call('PEXPIRE', KEYS[1], ttl)
  local now = now_ms()
  redis.call('ZADD', KEYS[2], 'XX', now + tonumber(ttl), id)
  local tenant = redis.call('HGET', KEYS[1], 't')
  if tenant then
    redis.call('ZADD', tenant_prefix .. tenant, 'XX', now + tonumber(ttl), id)
  end
end
";

/// A script whose first line is `shebang` (Redis 7's flags) and whose body may
/// call the [`PRELUDE`].
fn script(shebang: &str, body: &str) -> Script {
    Script::new(&format!("{shebang}{PRELUDE}{body}"))
}

/// Creates a session unless a limit is reached. KEYS: session, index, the tenant's
/// index. ARGV: config, state, ttl ms, limit, id, tenant limit (0: none), tenant.
/// Returns `{live count after, 0}`, `{-1, 0}` when full, `{-2, 0}` when the id is
/// taken, `{-3, ms until the tenant's oldest session expires}` when the tenant is
/// at its limit.
pub static CREATE: LazyLock<Script> = LazyLock::new(|| {
    script(
        // A flagged script (Redis 7): refused whole, before it runs, while Redis
        // is out of memory, so that a create never half-writes.
        "#!lua",
        r"
local now = now_ms()
redis.call('ZREMRANGEBYSCORE', KEYS[2], '-inf', now)
local live = redis.call('ZCARD', KEYS[2])
if live >= tonumber(ARGV[4]) then return {-1, 0} end
redis.call('ZREMRANGEBYSCORE', KEYS[3], '-inf', now)
local tenant_limit = tonumber(ARGV[6])
if tenant_limit > 0 and redis.call('ZCARD', KEYS[3]) >= tenant_limit then
  local oldest = redis.call('ZRANGE', KEYS[3], 0, 0, 'WITHSCORES')
  return {-3, math.max(0, tonumber(oldest[2]) - now)}
end
if redis.call('EXISTS', KEYS[1]) == 1 then return {-2, 0} end
redis.call('HSET', KEYS[1], 'v', 1, 'c', ARGV[1], 's', ARGV[2], 't', ARGV[7])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
redis.call('ZADD', KEYS[2], now + tonumber(ARGV[3]), ARGV[5])
redis.call('ZADD', KEYS[3], now + tonumber(ARGV[3]), ARGV[5])
return {live + 1, 0}
",
    )
});

/// Reads a session and renews its expiry (in the index and its tenant's). KEYS:
/// session, index. ARGV: ttl ms, id, `1` to include the configuration, the tenant
/// index prefix. Returns nil, or `[version, config or nil, state]`.
pub static LOAD: LazyLock<Script> = LazyLock::new(|| {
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

/// Writes the state if the version is still the one read. KEYS: session, index.
/// ARGV: expected version, state, ttl ms, id, the tenant index prefix. Returns 1
/// written, 0 conflict, -1 gone.
pub static COMPARE_AND_SET: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Refused whole while Redis is out of memory, like `CREATE`.
        "#!lua",
        r"
local v = redis.call('HGET', KEYS[1], 'v')
if not v then return -1 end
if v ~= ARGV[1] then return 0 end
redis.call('HINCRBY', KEYS[1], 'v', 1)
redis.call('HSET', KEYS[1], 's', ARGV[2])
renew(ARGV[3], ARGV[4], ARGV[5])
return 1
",
    )
});

/// Deletes a session. KEYS: session, index. ARGV: id, the tenant index prefix.
/// Returns 1 deleted, 0 absent.
pub static DELETE: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Frees memory: allowed out of memory.
        "#!lua flags=allow-oom",
        r"
local tenant = redis.call('HGET', KEYS[1], 't')
if tenant then redis.call('ZREM', ARGV[2] .. tenant, ARGV[1]) end
local n = redis.call('DEL', KEYS[1])
redis.call('ZREM', KEYS[2], ARGV[1])
return n
",
    )
});

/// Prunes expired members of the index and counts the rest. KEYS: index.
pub static COUNT: LazyLock<Script> = LazyLock::new(|| {
    script(
        // Prunes: allowed out of memory.
        "#!lua flags=allow-oom",
        r"
redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', now_ms())
return redis.call('ZCARD', KEYS[1])
",
    )
});
