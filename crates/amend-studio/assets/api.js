// The studio's HTTP API. Every call answers JSON; errors carry {"error": "..."}.

async function call(method, path, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const response = await fetch(path, options);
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
