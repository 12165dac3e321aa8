// The studio's HTTP API. Every call answers JSON; errors carry {"error": "..."}.
//
// Beyond loopback the server asks every request for its access code. The link it printed
// (http://ADDR:PORT/?token=...) carries the code once; the server's answer to it sets a cookie,
// which the browser sends with every later request: the page's own files and these calls.
// Without it the server answers 401, and the page says how to get in.

// What the page shows a person whose browser lacks the access code.
export const ACCESS_MESSAGE = "This page needs the link with its access code from the experimenter's screen.";

let denied = () => {};

// Calls `handler` whenever the server refuses a call for want of the access code.
export function onDenied(handler) {
  denied = handler;
}

async function call(method, path, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const response = await fetch(path, options);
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
  begin: (token) => call("POST", session(token, "begin")),
  drag: (token, request) => call("POST", session(token, "drag"), request),
  correct: (token, request) => call("POST", session(token, "correct"), request),
  ratings: (token, corrected, planned) => call("POST", session(token, "ratings"), { corrected, planned }),
  answer: (token, choice) => call("POST", session(token, "answer"), { choice }),
  stop: (token) => call("POST", session(token, "stop")),
  statements: (token, answers) => call("POST", session(token, "statements"), { answers }),
  timing: (token, kind, ms) => call("POST", session(token, "timings"), { kind, ms }),
};
