// One WebSocket to /ws: binary protobuf envelopes, a client-wide message sequence, reconnect with
// backoff. It knows nothing about the UI; the owner reacts through the callbacks.
import { reconnectDelayMs } from "./backoff";
import { decodeServerMessage, encodeClientMessage, type pb } from "./protocol";

export interface ConnectionEvents {
  onOpen(): void;
  onMessage(message: pb.ServerMessage): void;
  onClose(willRetryInMs: number): void;
  onProtocolError(detail: string): void;
}

// Bigger messages than this are refused by the client too (a 4096² JPEG at high quality is far below).
const kMaxInboundBytes = 64 * 1024 * 1024;

export class ServerConnection {
  private socket: WebSocket | null = null;
  private nextSeq = 1;
  private failedAttempts = 0;
  private retryTimer: ReturnType<typeof setTimeout> | null = null;
  private closedByUs = false;

  constructor(
    private readonly url: string,
    private readonly events: ConnectionEvents,
  ) {}

  get isOpen(): boolean {
    return this.socket?.readyState === WebSocket.OPEN;
  }

  connect(): void {
    this.closedByUs = false;
    this.clearRetry();
    const socket = new WebSocket(this.url);
    socket.binaryType = "arraybuffer";
    socket.onopen = () => this.events.onOpen();
    socket.onmessage = (event: MessageEvent) => {
      if (!(event.data instanceof ArrayBuffer)) {
        this.events.onProtocolError("the server sent a text message; expected binary protobuf");
        return;
      }
      if (event.data.byteLength > kMaxInboundBytes) {
        this.events.onProtocolError(`message of ${event.data.byteLength} bytes ignored (too large)`);
        return;
      }
      const result = decodeServerMessage(new Uint8Array(event.data));
      if (result.ok) this.events.onMessage(result.message);
      else this.events.onProtocolError(`undecodable message: ${result.error}`);
    };
    socket.onclose = () => {
      if (this.socket !== socket) return;
      this.socket = null;
      if (this.closedByUs) return;
      const delay = reconnectDelayMs(this.failedAttempts++, Math.random());
      this.retryTimer = setTimeout(() => this.connect(), delay);
      this.events.onClose(delay);
    };
    // onerror is always followed by onclose, which does the work.
    socket.onerror = () => undefined;
    this.socket = socket;
  }

  // Called once the server has welcomed us: the next drop retries quickly again.
  markHealthy(): void {
    this.failedAttempts = 0;
  }

  // Drops the current socket and connects again at once (e.g. to start a fresh session).
  reconnectNow(): void {
    const old = this.socket;
    this.socket = null;
    if (old !== null) old.close();
    this.connect();
  }

  // Sends one envelope and returns the seq it carries, or null when not connected (the caller
  // resends state after the next Welcome, so nothing is queued here).
  send(message: Omit<pb.IClientMessage, "seq">): number | null {
    const socket = this.socket;
    if (socket === null || socket.readyState !== WebSocket.OPEN) return null;
    const seq = this.nextSeq++;
    socket.send(encodeClientMessage({ ...message, seq }));
    return seq;
  }

  close(): void {
    this.closedByUs = true;
    this.clearRetry();
    this.socket?.close();
    this.socket = null;
  }

  private clearRetry(): void {
    if (this.retryTimer !== null) clearTimeout(this.retryTimer);
    this.retryTimer = null;
  }
}
