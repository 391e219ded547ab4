// The live link: one websocket per page, reconnecting with back-off. A ping
// every few seconds notices a dead link (phones drop sockets without closing
// them) and keeps the server clock offset fresh.

const PING_EVERY_MS = 5000;
const SILENT_LIMIT_MS = 15000;
const MAX_BACKOFF_MS = 15000;

export class LiveLink {
  constructor(path, { onMessage, onState }) {
    this.path = path;
    this.onMessage = onMessage;
    this.onState = onState;
    this.attempt = 0;
    this.socket = null;
    this.retryTimer = null;
    this.lastHeard = 0;
    this.wanted = true;
  }

  start() {
    this.open();
    setInterval(() => this.heartbeat(), PING_EVERY_MS);
    window.addEventListener("online", () => this.retryNow());
    document.addEventListener("visibilitychange", () => {
      if (document.visibilityState === "visible") this.retryNow();
    });
  }

  open() {
    clearTimeout(this.retryTimer);
    this.retryTimer = null;
    const scheme = location.protocol === "https:" ? "wss://" : "ws://";
    const socket = new WebSocket(scheme + location.host + this.path);
    this.socket = socket;
    this.onState({ state: "connecting" });
    socket.onopen = () => {
      this.attempt = 0;
      this.lastHeard = Date.now();
      this.onState({ state: "live" });
    };
    socket.onmessage = (event) => {
      this.lastHeard = Date.now();
      const message = JSON.parse(event.data);
      // The server sends what changed in one frame per tick; each message is
      // handled as if it came alone, with the frame's clock.
      if (message.type !== "batch") this.onMessage(message);
      else for (const one of message.messages) this.onMessage({ server_time: message.server_time, ...one });
    };
    socket.onclose = () => {
      if (this.socket === socket) this.scheduleRetry();
    };
  }

  scheduleRetry() {
    if (this.retryTimer || !this.wanted) return;
    // 1, 2, 4, 8, 15 s with a little jitter, so a yard full of phones does not
    // hammer the server in step after it restarts.
    const base = Math.min(MAX_BACKOFF_MS, 1000 * 2 ** this.attempt);
    const delay = Math.round(base * (0.8 + Math.random() * 0.4));
    this.attempt += 1;
    this.onState({ state: "lost", retryAt: Date.now() + delay, attempt: this.attempt });
    this.retryTimer = setTimeout(() => this.open(), delay);
  }

  // No more retries (the session is over): a login is needed, not another try.
  stop() {
    this.wanted = false;
    clearTimeout(this.retryTimer);
    this.retryTimer = null;
    const socket = this.socket;
    this.socket = null;
    if (socket) socket.close();
  }

  retryNow() {
    if (!this.wanted) return;
    if (this.socket && this.socket.readyState <= WebSocket.OPEN) return;
    this.open();
  }

  heartbeat() {
    const socket = this.socket;
    if (!socket || socket.readyState !== WebSocket.OPEN) return;
    if (Date.now() - this.lastHeard > SILENT_LIMIT_MS) {
      this.socket = null;
      socket.close();
      this.scheduleRetry();
      return;
    }
    socket.send(JSON.stringify({ type: "ping" }));
  }
}
