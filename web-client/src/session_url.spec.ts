import { describe, expect, it } from "vitest";
import { readSession, webSocketUrl, withSession, withoutSession } from "./session_url";

describe("session URL", () => {
  it("reads session and token", () => {
    expect(readSession("http://h:1/?session=abc&token=t0k")).toEqual({ sessionId: "abc", token: "t0k" });
  });

  it("treats a missing, empty or malformed half as no session", () => {
    expect(readSession("http://h/")).toBeNull();
    expect(readSession("http://h/?session=abc")).toBeNull();
    expect(readSession("http://h/?session=&token=x")).toBeNull();
    expect(readSession(`http://h/?session=${"a".repeat(300)}&token=x`)).toBeNull();
    expect(readSession("http://h/?session=a%0Ab&token=x")).toBeNull();
  });

  it("writes credentials and keeps other parameters and the hash", () => {
    const href = withSession("http://h:8080/?debug=1#panel", { sessionId: "s 1", token: "a+b/c" });
    const url = new URL(href);
    expect(url.searchParams.get("debug")).toBe("1");
    expect(url.hash).toBe("#panel");
    expect(readSession(href)).toEqual({ sessionId: "s 1", token: "a+b/c" });
  });

  it("replaces old credentials and can remove them", () => {
    const first = withSession("http://h/", { sessionId: "one", token: "1" });
    const second = withSession(first, { sessionId: "two", token: "2" });
    expect(readSession(second)).toEqual({ sessionId: "two", token: "2" });
    expect(readSession(withoutSession(second))).toBeNull();
    expect(new URL(withoutSession("http://h/?x=1&session=a&token=b")).search).toBe("?x=1");
  });

  it("derives the same-origin WebSocket URL", () => {
    expect(webSocketUrl("http://127.0.0.1:8080/?session=a")).toBe("ws://127.0.0.1:8080/ws");
    expect(webSocketUrl("https://lab.example.org/fluo/")).toBe("wss://lab.example.org/ws");
  });
});
