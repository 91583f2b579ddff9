// The WebSocket stream of the mirrored scene: scene once, then frames; stale when vr_sync says
// so or when no frame came for page_stale_after_s (the stream stopped, the socket closed).

export class Stream {
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers; // {scene(msg), frame(msg), status(state, text)}
    this.socket = null;
    this.lastFrameMs = null;
    this.staleAfterMs = 1000;
    this.state = "connecting";
    this.framesReceived = 0;
  }

  connect() {
    const socket = new WebSocket(this.url);
    this.socket = socket;
    socket.onmessage = (event) => this.receive(JSON.parse(event.data));
    socket.onclose = () => {
      this.socket = null;
      this.setState("stale", "no connection to vr_sync");
      setTimeout(() => this.connect(), 1000);
    };
  }

  receive(msg) {
    if (msg.type === "scene") {
      this.staleAfterMs = 1000 * msg.page_stale_after_s;
      this.handlers.scene(msg);
    } else if (msg.type === "registration") {
      this.handlers.registration(msg);
    } else if (msg.type === "frame") {
      this.framesReceived += 1;
      this.lastFrameMs = performance.now();
      this.handlers.frame(msg);
      if (msg.stale) this.setState("stale", msg.stale_text || "vr_sync shows stale");
      else this.setState("live", `live: step ${msg.step}`);
    }
  }

  /** Called every animation frame: a stream that stopped turns the view stale. */
  check(nowMs) {
    if (this.lastFrameMs !== null && nowMs - this.lastFrameMs > this.staleAfterMs &&
        this.state === "live") {
      const s = ((nowMs - this.lastFrameMs) / 1000).toFixed(1);
      this.setState("stale", `no frame from vr_sync for ${s} s`);
    }
  }

  send(msg) {
    if (this.socket && this.socket.readyState === WebSocket.OPEN) {
      this.socket.send(JSON.stringify(msg));
    }
  }

  setState(state, text) {
    this.state = state;
    this.handlers.status(state, text);
  }
}
