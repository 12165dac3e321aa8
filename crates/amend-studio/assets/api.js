// The studio's HTTP API. Every call answers JSON; errors carry {"error": "..."}.
//
// Beyond loopback the server asks every request for its access code. The link it printed
// (http://ADDR:PORT/?token=...) carries the code once; the server's answer to it sets a cookie,
// which the browser sends with every later request: the page's own files and these calls.
// Without it the server answers 401, and the page says how to get in.
//
// When the server does not answer at all (it stopped, the network dropped), a call waits and
// tries again by itself, RETRY_FIRST_MS after the failure and then twice as long each time up
// to RETRY_MAX_MS, for as long as it takes; the page shows a banner meanwhile. A call that
// reaches the server on a retry may find its first attempt arrived after all (the answer was
// what got lost): its error then carries `retried`, and the page reloads the session instead
// of showing a message.

// What the page shows a person whose browser lacks the access code.
export const ACCESS_MESSAGE = "This page needs the link with its access code from the experimenter's screen.";

// The first wait after a call finds no server, and the longest.
export const RETRY_FIRST_MS = 500;
export const RETRY_MAX_MS = 4000;

let denied = () => {};
let connection = () => {};
// Calls waiting for the server; the banner shows while any does.
let waiting = 0;

// Calls `handler` whenever the server refuses a call for want of the access code.
export function onDenied(handler) {
  denied = handler;
}

// Calls `handler(false)` when a call finds no server, and `handler(true)` once every waiting
// call has reached it again.
export function onConnection(handler) {
  connection = handler;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// fetch, tried again with growing waits while the server does not answer. Says whether a
// retry was needed.
async function reach(path, options) {
  let wait = RETRY_FIRST_MS;
  for (let attempt = 0; ; attempt++) {
    try {
      const response = await fetch(path, options);
      if (attempt > 0 && --waiting === 0) connection(true);
      return { response, retried: attempt > 0 };
    } catch (e) {
      // fetch rejects (a TypeError) only when no answer came: the server is unreachable.
      if (attempt === 0 && waiting++ === 0) connection(false);
      await sleep(wait);
      wait = Math.min(RETRY_MAX_MS, wait * 2);
    }
  }
}

async function call(method, path, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const { response, retried } = await reach(path, options);
  if (response.status === 401) {
    denied();
    const error = new Error(ACCESS_MESSAGE);
    error.status = 401;
    throw error;
  }
  if (response.status === 204) return null;
  const data = await response.json().catch(() => ({ error: `HTTP ${response.status}` }));
  if (!response.ok) {
    const error = new Error(data.error || `HTTP ${response.status}`);
    error.status = response.status;
    error.retried = retried;
    throw error;
  }
  return data;
}

const session = (token, action) => `/api/sessions/${encodeURIComponent(token)}${action ? "/" + action : ""}`;

export const api = {
  info: () => call("GET", "/api/info"),
  sessions: () => call("GET", "/api/sessions"),
  create: (mode, participant) => call("POST", "/api/sessions", participant ? { mode, participant } : { mode }),
  load: (token) => call("GET", session(token)),
  intake: (token, consent, answers) => call("POST", session(token, "intake"), { consent, answers }),
  begin: (token) => call("POST", session(token, "begin")),
  drag: (token, request) => call("POST", session(token, "drag"), request),
  correct: (token, request) => call("POST", session(token, "correct"), request),
  ratings: (token, corrected, planned) => call("POST", session(token, "ratings"), { corrected, planned }),
  answer: (token, choice) => call("POST", session(token, "answer"), { choice }),
  stop: (token) => call("POST", session(token, "stop")),
  statements: (token, answers) => call("POST", session(token, "statements"), { answers }),
  // A latency the page measured: `ms` to the frame drawn, `presented` to the next animation
  // frame after it, the preview drawn (drags).
  timing: (token, kind, ms, presented, preview) =>
    call("POST", session(token, "timings"), { kind, ms, presented_ms: presented, ...(preview === undefined ? {} : { preview }) }),
};
