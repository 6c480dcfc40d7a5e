// Reconnect delays: exponential with full jitter, so a restarted server is not hit by every
// browser at the same instant.

export interface BackoffPolicy {
  baseMs: number;
  maxMs: number;
}

export const kDefaultBackoff: BackoffPolicy = Object.freeze({ baseMs: 500, maxMs: 10_000 });

// `attempt` counts failed tries since the last good connection (0 = first retry); `random` in [0,1).
export function reconnectDelayMs(attempt: number, random: number, policy: BackoffPolicy = kDefaultBackoff): number {
  const exponent = Math.min(Math.max(0, Math.floor(attempt)), 30);
  const ceiling = Math.min(policy.maxMs, policy.baseMs * 2 ** exponent);
  // Half fixed, half jitter: never 0 ms (a tight loop), never more than the ceiling.
  const r = Math.min(Math.max(random, 0), 1);
  return Math.round(ceiling * (0.5 + 0.5 * r));
}
