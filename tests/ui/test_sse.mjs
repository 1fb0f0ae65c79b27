// The page's SSE parser (server/ui/sse.mjs) against the WHATWG rules it implements: line ends,
// fields, comments, ids that persist, retry, and chunks split anywhere. Run: node --test.

import assert from "node:assert/strict";
import { test } from "node:test";

import { SseParser } from "../../server/ui/sse.mjs";

// What the daemon sends (server/events/event_streams.hpp).
const kStream =
  "retry: 3000\n\n" +
  'id: 0:0\nevent: transitions\ndata: {"buffer_size":0,"model_version":0,"total_pushed":0}\n\n' +
  ": keep-alive\n\n" +
  'id: 300:0\nevent: transitions\ndata: {"buffer_size":300,"model_version":1,"total_pushed":300}\n\n' +
  'id: 300:1\nevent: refit\ndata: {"model_version":1,"nonzero":5}\n\n' +
  'event: end\ndata: {"reason":"deleted"}\n\n';

function parseAll(chunks) {
  const p = new SseParser();
  const events = [];
  for (const c of chunks) events.push(...p.push(c));
  return { events, parser: p };
}

test("the daemon's stream, in one chunk", () => {
  const { events, parser } = parseAll([kStream]);
  assert.deepEqual(
    events.map((e) => [e.type, e.id]),
    [
      ["transitions", "0:0"],
      ["transitions", "300:0"],
      ["refit", "300:1"],
      ["end", "300:1"], // an event without an id keeps the last one
    ],
  );
  assert.equal(JSON.parse(events[2].data).nonzero, 5);
  assert.equal(parser.retry, 3000);
});

test("the same events whatever the chunks, split at every position", () => {
  const whole = parseAll([kStream]).events;
  for (let i = 0; i <= kStream.length; i++) {
    assert.deepEqual(parseAll([kStream.slice(0, i), kStream.slice(i)]).events, whole, `split at ${i}`);
  }
  assert.deepEqual(parseAll([...kStream]).events, whole, "one character at a time");
});

test("CRLF and CR end lines as LF does, also when split between chunks", () => {
  for (const eol of ["\n", "\r\n", "\r"]) {
    const text = `event: a${eol}data: x${eol}data: y${eol}${eol}`;
    for (let i = 0; i <= text.length; i++) {
      const { events } = parseAll([text.slice(0, i), text.slice(i)]);
      assert.deepEqual(events, [{ type: "a", data: "x\ny", id: "" }], JSON.stringify([eol, i]));
    }
  }
});

test("fields: no space after the colon, unknown fields, a bare field name", () => {
  const { events } = parseAll(["data:a\nfoo: bar\ndata\nevent:x\n\n"]);
  assert.deepEqual(events, [{ type: "x", data: "a\n", id: "" }]);
});

test("nothing is dispatched without data, and a cut-off event is dropped", () => {
  assert.deepEqual(parseAll(["event: a\n\nid: 5\n\n"]).events, []);
  assert.deepEqual(parseAll(["data: never ended\n"]).events, []);
  const { events } = parseAll(["id: 5\n\ndata: x\n\n"]);
  assert.deepEqual(events, [{ type: "message", data: "x", id: "5" }]);
});

test("retry takes digits only", () => {
  assert.equal(parseAll(["retry: 12x\n\n"]).parser.retry, null);
  assert.equal(parseAll(["retry: 250\n\n"]).parser.retry, 250);
});
