// The page URL carries the session (`/?session=ID&token=T`) so that reloading or copying the URL
// rejoins the same session. Other query parameters and the hash are kept.

export interface SessionCredentials {
  sessionId: string;
  token: string;
}

// Ids and tokens are opaque to the client; anything absurdly long or with control characters is
// treated as absent rather than sent to the server.
const kMaxCredentialLength = 256;
// eslint-disable-next-line no-control-regex
const kControlChars = /[\u0000-\u001f\u007f]/;

function usable(value: string | null): value is string {
  return value !== null && value.length > 0 && value.length <= kMaxCredentialLength && !kControlChars.test(value);
}

export function readSession(href: string): SessionCredentials | null {
  const url = new URL(href);
  const sessionId = url.searchParams.get("session");
  const token = url.searchParams.get("token");
  if (!usable(sessionId) || !usable(token)) return null;
  return { sessionId, token };
}

export function withSession(href: string, credentials: SessionCredentials): string {
  const url = new URL(href);
  url.searchParams.set("session", credentials.sessionId);
  url.searchParams.set("token", credentials.token);
  return url.toString();
}

export function withoutSession(href: string): string {
  const url = new URL(href);
  url.searchParams.delete("session");
  url.searchParams.delete("token");
  return url.toString();
}

// The same-origin WebSocket endpoint for a page URL (ws: for http:, wss: for https:).
export function webSocketUrl(href: string): string {
  const url = new URL(href);
  const scheme = url.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${url.host}/ws`;
}
