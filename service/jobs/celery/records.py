"""Job records in Redis, the state that API replicas and Celery workers share.

Keys (``p`` is the prefix, default ``graingrasp``):
- ``p:job:{id}``: a hash per job: kind, state, options (JSON), points / contact_map (.npy bytes,
  dropped once the job ends), owner, created, started, finished, attempts, progress_done,
  progress_total, worker (host:pid of the process running it), cancel ("1" when asked),
  published ("1" once the Celery message went out), reaped (when an API last published a running
  job again because its worker's heartbeat had expired), result / error (JSON). It expires
  ``result_ttl_s`` after the job ended.
- ``p:queued``: sorted set of queued job ids by creation time (the queue bound counts it);
  ``p:queued:{owner}`` the same for one API key's jobs (the per-key bound counts it).
- ``p:running``: set of running job ids.
- ``p:finished:{state}``: counters of jobs that ended in each state.
- ``p:redeliveries``: how often a job was started again because its worker died.
- ``p:worker:{host}:{pid}``: a heartbeat per worker process, expiring after 15 s.

State changes that must not race (accept under the queue bound, claim, finish, cancel) are Lua
scripts, so they are atomic across any number of API replicas and workers.
"""

from __future__ import annotations

import json

FIELDS = (
    "kind",
    "state",
    "options",
    "owner",
    "created",
    "started",
    "finished",
    "attempts",
    "progress_done",
    "progress_total",
    "cancel",
    "error",
)
HEARTBEAT_TTL_S = 15

#: KEYS: job, queued, the owner's queued set. ARGV: depth, created, id, per-key depth (0: none),
#: then field/value pairs. 1 accepted, 0 queue full, -1 the key's share full.
ACCEPT = """
if redis.call('ZCARD', KEYS[2]) >= tonumber(ARGV[1]) then return 0 end
local per_key = tonumber(ARGV[4])
if per_key > 0 and redis.call('ZCARD', KEYS[3]) >= per_key then return -1 end
redis.call('HSET', KEYS[1], unpack(ARGV, 5))
redis.call('ZADD', KEYS[2], ARGV[2], ARGV[3])
redis.call('ZADD', KEYS[3], ARGV[2], ARGV[3])
return 1
"""

#: KEYS: job, queued, running, redeliveries. ARGV: id, now, max_attempts, timeout_s, worker (host:pid),
#: the worker the record named when the caller looked, and '1' if that worker was alive then.
#: Returns {verdict, attempts}: 'run'; 'skip' (ended or unknown, or running on a live worker: a
#: duplicate message); 'exhausted' (a dead worker's job out of attempts); 'overdue' (started longer
#: ago than the limit, so it was killed for time).
CLAIM = """
local state = redis.call('HGET', KEYS[1], 'state')
if state ~= 'queued' and state ~= 'running' then return {'skip', 0} end
local attempts = tonumber(redis.call('HGET', KEYS[1], 'attempts') or '0')
if state == 'running' then
  -- Claimed meanwhile, or its worker lives: this message is a copy (a republish, a restore).
  if (redis.call('HGET', KEYS[1], 'worker') or '') ~= ARGV[6] or ARGV[7] == '1' then
    return {'skip', attempts}
  end
  redis.call('INCR', KEYS[4])
  local started = tonumber(redis.call('HGET', KEYS[1], 'started') or ARGV[2])
  if tonumber(ARGV[2]) - started > tonumber(ARGV[4]) then return {'overdue', attempts} end
  if attempts >= tonumber(ARGV[3]) then return {'exhausted', attempts} end
end
attempts = attempts + 1
redis.call('HSET', KEYS[1], 'state', 'running', 'started', ARGV[2], 'attempts', attempts,
           'progress_done', 0, 'progress_total', 0, 'worker', ARGV[5])
redis.call('ZREM', KEYS[2], ARGV[1])
redis.call('ZREM', KEYS[2] .. ':' .. (redis.call('HGET', KEYS[1], 'owner') or ''), ARGV[1])
redis.call('SADD', KEYS[3], ARGV[1])
return {'run', attempts}
"""

#: KEYS: job, queued, running, finished counter prefix. ARGV: id, state, now, ttl, field, json.
#: Ends a job that has not ended; returns 1 if it did, 0 if it had already ended.
FINISH = """
local state = redis.call('HGET', KEYS[1], 'state')
if state ~= 'queued' and state ~= 'running' then return 0 end
redis.call('HSET', KEYS[1], 'state', ARGV[2], 'finished', ARGV[3], ARGV[5], ARGV[6])
redis.call('HDEL', KEYS[1], 'points', 'contact_map')
redis.call('ZREM', KEYS[2], ARGV[1])
redis.call('ZREM', KEYS[2] .. ':' .. (redis.call('HGET', KEYS[1], 'owner') or ''), ARGV[1])
redis.call('SREM', KEYS[3], ARGV[1])
redis.call('INCR', KEYS[4] .. ARGV[2])
redis.call('EXPIRE', KEYS[1], math.floor(tonumber(ARGV[4])))
return 1
"""

#: KEYS: job, queued, finished counter prefix. ARGV: id, now, ttl, error json.
#: 'cancelled' (it was queued), 'requested' (running: its worker stops at its next check), 'ended'.
CANCEL = """
local state = redis.call('HGET', KEYS[1], 'state')
if state == 'queued' then
  redis.call('HSET', KEYS[1], 'state', 'cancelled', 'finished', ARGV[2], 'cancel', '1', 'error', ARGV[4])
  redis.call('HDEL', KEYS[1], 'points', 'contact_map')
  redis.call('ZREM', KEYS[2], ARGV[1])
  redis.call('ZREM', KEYS[2] .. ':' .. (redis.call('HGET', KEYS[1], 'owner') or ''), ARGV[1])
  redis.call('INCR', KEYS[3] .. 'cancelled')
  redis.call('EXPIRE', KEYS[1], math.floor(tonumber(ARGV[3])))
  return 'cancelled'
elseif state == 'running' then
  redis.call('HSET', KEYS[1], 'cancel', '1')
  return 'requested'
end
return 'ended'
"""


class Keys:
    def __init__(self, prefix: str = "graingrasp"):
        self.prefix = prefix
        self.queued = f"{prefix}:queued"
        self.running = f"{prefix}:running"
        self.finished = f"{prefix}:finished:"
        self.redeliveries = f"{prefix}:redeliveries"
        self.worker_pattern = f"{prefix}:worker:*"

    def job(self, job_id: str) -> str:
        return f"{self.prefix}:job:{job_id}"

    def worker(self, name: str) -> str:
        """The heartbeat key of the worker process ``name`` (host:pid, as job records name it)."""
        return f"{self.prefix}:worker:{name}"


def decode(raw: dict) -> dict:
    """A job hash from Redis (bytes keys and values) as Python values; points stay bytes."""
    out: dict = {}
    for k, v in raw.items():
        k = k.decode() if isinstance(k, bytes) else k
        if k in ("points", "contact_map"):
            out[k] = v
            continue
        v = v.decode() if isinstance(v, bytes) else v
        if k in ("created", "started", "finished"):
            out[k] = float(v) if v not in ("", None) else None
        elif k in ("attempts", "progress_done", "progress_total"):
            out[k] = int(v)
        elif k in ("result", "error"):
            out[k] = json.loads(v) if v else None
        else:
            out[k] = v
    return out
