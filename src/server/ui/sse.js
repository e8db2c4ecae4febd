// Server-Sent Events read with fetch() and a stream reader rather than
// EventSource, because EventSource cannot send an Authorization header and an API
// key in the URL would leak into logs. It sends Last-Event-ID itself when it
// reconnects, so the server replays what the tab missed.

import { headers, problemOf, ApiError } from "./api.js";

// Splits a text stream into SSE events ({event, data, id}), as the HTML standard's
// parsing rules do: lines end in CRLF, LF or CR; ':' starts a comment; a blank line
// dispatches; "data" lines join with LF.
export class SseParser {
  constructor(onEvent) {
    this.onEvent = onEvent;
    this.buffer = "";
    this.reset();
    this.lastId = null;
    this.retry = null;
  }

  reset() {
    this.event = "";
    this.data = [];
    this.id = null;
  }

  push(text) {
    this.buffer += text;
    for (;;) {
      const match = /\r\n|\r|\n/.exec(this.buffer);
      // A lone CR at the end may be the first half of CRLF: wait for more.
      if (!match || (match[0] === "\r" && match.index === this.buffer.length - 1)) break;
      const line = this.buffer.slice(0, match.index);
      this.buffer = this.buffer.slice(match.index + match[0].length);
      this.line(line);
    }
  }

  line(line) {
    if (line === "") {
      if (this.id !== null) this.lastId = this.id;
      if (this.data.length > 0) {
        this.onEvent({
          event: this.event || "message",
          data: this.data.join("\n"),
          id: this.lastId,
        });
      }
      this.reset();
      return;
    }
    if (line.startsWith(":")) return;
    const colon = line.indexOf(":");
    const field = colon < 0 ? line : line.slice(0, colon);
    let value = colon < 0 ? "" : line.slice(colon + 1);
    if (value.startsWith(" ")) value = value.slice(1);
    if (field === "event") this.event = value;
    else if (field === "data") this.data.push(value);
    else if (field === "id" && !value.includes("\0")) this.id = value;
    else if (field === "retry" && /^\d+$/.test(value)) this.retry = Number(value);
  }
}

// Reads `path` as an event stream until `stop()` or an `end` event; reconnects
// after a dropped connection with Last-Event-ID. Calls `on.event(e)`,
// `on.status(text)`, and `on.refused(error)` for an answer other than 200 (then
// it stops: a 401 or 404 does not heal by retrying).
export function openStream(path, on) {
  const controller = new AbortController();
  let stopped = false;
  const parser = new SseParser((e) => {
    on.event(e);
    if (e.event === "end") stopped = true;
  });

  async function run() {
    while (!stopped) {
      try {
        const extra = { Accept: "text/event-stream" };
        if (parser.lastId !== null) extra["Last-Event-ID"] = parser.lastId;
        const response = await fetch(path, {
          headers: headers(extra),
          signal: controller.signal,
          cache: "no-store",
        });
        if (!response.ok) {
          stopped = true;
          on.refused(new ApiError(response.status, await problemOf(response)));
          return;
        }
        on.status("live");
        const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          parser.push(value);
          if (stopped) {
            reader.cancel().catch(() => {});
            break;
          }
        }
      } catch (error) {
        if (controller.signal.aborted) return;
        on.status(`reconnecting (${error.message || error})`);
      }
      if (stopped) break;
      on.status("reconnecting");
      await new Promise((resolve) => setTimeout(resolve, parser.retry ?? 1000));
    }
  }

  run();
  return {
    stop() {
      stopped = true;
      controller.abort();
    },
  };
}
