// Server-sent events over fetch(): the text/event-stream parser of the WHATWG HTML standard
// (section "Parsing an event stream"), and a feed that reconnects with Last-Event-ID.
//
// Why not EventSource: it cannot send an Authorization header, and the daemon's token must
// not travel in the URL (proxies and browser history keep URLs) nor in a cookie (which any
// other page could make the browser send). fetch() sends the header and reads the body as a
// stream, so the page implements the few lines of SSE it needs itself.

export class SseParser {
  constructor() {
    this.buffer = "";
    this.pendingCR = false; // the last chunk ended in CR: a following LF belongs to it
    this.resetEvent();
    this.lastEventId = "";
    this.retry = null;
  }

  resetEvent() {
    this.data = [];
    this.eventType = "";
    this.hasData = false;
  }

  // Feeds decoded text; returns the events it completed: {type, data, id}.
  push(text) {
    const events = [];
    let s = text;
    if (this.pendingCR && s.startsWith("\n")) s = s.slice(1);
    this.pendingCR = false;
    this.buffer += s;
    let start = 0;
    for (let i = 0; i < this.buffer.length; i++) {
      const c = this.buffer[i];
      if (c !== "\n" && c !== "\r") continue;
      const line = this.buffer.slice(start, i);
      if (c === "\r") {
        if (i + 1 === this.buffer.length) {
          this.pendingCR = true;
        } else if (this.buffer[i + 1] === "\n") {
          i++;
        }
      }
      start = i + 1;
      const event = this.line(line);
      if (event) events.push(event);
    }
    this.buffer = this.buffer.slice(start);
    return events;
  }

  line(line) {
    if (line === "") {
      if (!this.hasData) {
        this.resetEvent();
        return null;
      }
      const event = {
        type: this.eventType || "message",
        data: this.data.join("\n"),
        id: this.lastEventId,
      };
      this.resetEvent();
      return event;
    }
    if (line.startsWith(":")) return null;
    const colon = line.indexOf(":");
    const field = colon < 0 ? line : line.slice(0, colon);
    let value = colon < 0 ? "" : line.slice(colon + 1);
    if (value.startsWith(" ")) value = value.slice(1);
    if (field === "data") {
      this.data.push(value);
      this.hasData = true;
    } else if (field === "event") {
      this.eventType = value;
    } else if (field === "id") {
      if (!value.includes("\0")) this.lastEventId = value;
    } else if (field === "retry") {
      if (/^[0-9]+$/.test(value)) this.retry = Number(value);
    }
    return null;
  }
}

// Reads `url`'s event stream with fetch(), calling onEvent({type, data, id}) per event, and
// reconnects after a broken stream (with Last-Event-ID, after the server's retry delay).
// Stops for good on an "end" event, on an answer that is not 200 (onFailure(status, body)
// is told), or on close().
export class EventFeed {
  constructor(url, { headers = () => ({}), onEvent, onState = () => {}, onFailure = () => {} }) {
    this.url = url;
    this.headers = headers;
    this.onEvent = onEvent;
    this.onState = onState;
    this.onFailure = onFailure;
    this.lastEventId = "";
    this.retryMs = 3000;
    this.closed = false;
    this.controller = null;
  }

  start() {
    this.run();
    return this;
  }

  close() {
    this.closed = true;
    if (this.controller) this.controller.abort();
  }

  async run() {
    while (!this.closed) {
      const ended = await this.once();
      if (ended || this.closed) return;
      this.onState("reconnecting");
      await new Promise((resolve) => setTimeout(resolve, this.retryMs));
    }
  }

  // One connection; true when the feed must not reconnect.
  async once() {
    this.controller = new AbortController();
    const headers = { Accept: "text/event-stream", ...this.headers() };
    if (this.lastEventId) headers["Last-Event-ID"] = this.lastEventId;
    let response;
    try {
      response = await fetch(this.url, {
        headers,
        cache: "no-store",
        signal: this.controller.signal,
      });
    } catch (e) {
      return this.closed;
    }
    if (response.status !== 200) {
      let body = null;
      try {
        body = await response.json();
      } catch (e) {
        body = null;
      }
      this.onFailure(response.status, body);
      return true;
    }
    this.onState("live");
    const parser = new SseParser();
    const reader = response.body.getReader();
    const decoder = new TextDecoder();
    try {
      while (true) {
        const { value, done } = await reader.read();
        if (done) break;
        for (const event of parser.push(decoder.decode(value, { stream: true }))) {
          if (event.id) this.lastEventId = event.id;
          if (event.type === "end") {
            this.onEvent(event);
            this.onState("ended");
            return true;
          }
          this.onEvent(event);
        }
        if (parser.retry !== null) this.retryMs = parser.retry;
      }
    } catch (e) {
      // A broken or aborted stream: reconnect unless closed.
    }
    return this.closed;
  }
}
