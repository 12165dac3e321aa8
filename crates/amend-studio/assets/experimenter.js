// The experimenter's view: the study sessions with their cells and progress, the balance per
// cell, and one session followed live (its progress and latest events, refreshed every
// second), voided or restored with a reason, and annotated with notes. The server answers
// this page's API only on the machine it runs on (loopback).
//
// One state object, replaced by each answer; rendering reads it. The live panel is built once
// per selected session and then only its changing parts are redrawn, so that a reason or a
// note being typed survives the refreshes.

import { LiveScene } from "./experimenter-scene.js";
import { el } from "./panels.js";

const OVERVIEW_EVERY_MS = 2000;
const LIVE_EVERY_MS = 1000;

const state = {
  ready: false,
  overview: null,
  selected: null,
  live: null,
  liveAt: null,
  error: null,
  busy: false,
  // What the 3D view last drew: the key of the live data it drew for, and the phase.
  drawn: null,
};
window.experimenterState = state;

async function call(method, path, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, options);
  } catch {
    throw new Error("The studio does not answer: is amend studio still running on this computer?");
  }
  const data = await response.json().catch(() => ({ error: `HTTP ${response.status}` }));
  if (!response.ok) throw new Error(data.error || `HTTP ${response.status}`);
  return data;
}

const session = (token, action) => `/api/experimenter/sessions/${encodeURIComponent(token)}${action ? "/" + action : ""}`;

const api = {
  overview: () => call("GET", "/api/experimenter/study"),
  live: (token) => call("GET", session(token)),
  // The participant's own view of the session (read only: a GET changes nothing).
  participantView: (token) => call("GET", `/api/sessions/${encodeURIComponent(token)}`),
  void: (token, reason) => call("POST", session(token, "void"), { reason }),
  restore: (token, reason) => call("POST", session(token, "restore"), { reason }),
  note: (token, text) => call("POST", session(token, "notes"), { text }),
};

const PHASES = {
  goal: "watching the goal",
  correct: "correcting",
  rate: "rating",
  ask: "answering a query",
  statements: "statements",
  done: "done",
};

// "2026-12-17T20:40:42.123Z" as "12-17 20:40:42".
const when = (at) => (at ? at.slice(5, 19).replace("T", " ") : "");
const clock = (at) => (at ? at.slice(11, 19) : "");

function ago(at) {
  const s = Math.max(0, Math.round((Date.now() - Date.parse(at)) / 1000));
  if (s < 60) return `${s} s ago`;
  if (s < 3600) return `${Math.floor(s / 60)} min ago`;
  return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min ago`;
}

function progressText(p) {
  if (p.finished) return `done (${p.parts} parts)`;
  const where = p.practice ? "practice round" : `part ${p.part} of ${p.parts}`;
  return `${where} · ${p.corrections} correction${p.corrections === 1 ? "" : "s"} · ${PHASES[p.phase] || p.phase}`;
}

function statusBadge(s) {
  if (s.voided) return el("span", { class: "badge voided", text: "voided" });
  if (s.progress.finished) return el("span", { class: "badge done", text: "finished" });
  return el("span", { class: "badge running", text: "running" });
}

function showError(error) {
  state.error = error ? String(error.message || error) : null;
  const box = document.getElementById("message");
  box.textContent = state.error || "";
  box.hidden = !state.error;
}

// ---- the overview ------------------------------------------------------------------------

function renderOverview() {
  const o = state.overview;
  if (!o) return;
  document.getElementById("protocol").textContent =
    `Protocol "${o.protocol}": ${o.sessions.length} study session${o.sessions.length === 1 ? "" : "s"}, ${o.sessions.filter((s) => s.voided).length} voided.`;
  const clashes = document.getElementById("clashes");
  clashes.hidden = o.label_clashes.length === 0;
  clashes.textContent = o.label_clashes.length
    ? `Labels that differ only in capitals, from before the studio treated them as one participant: ${o.label_clashes.map((p) => p.join(" / ")).join("; ")}. Void the one that should not count.`
    : "";
  const body = document.querySelector("#sessions tbody");
  body.replaceChildren(...o.sessions.map((s) => {
    const row = el("tr", {
      "data-token": s.token,
      class: [s.voided ? "voided" : "", s.token === state.selected ? "selected" : ""].join(" ").trim() || null,
      onclick: () => select(s.token),
    },
      el("td", { class: "participant", text: s.participant }),
      el("td", { text: s.cell === null ? "-" : String(s.cell) }),
      el("td", { text: s.scene }),
      el("td", { text: s.instruction || "" }),
      el("td", { text: s.order.join(" → ") }),
      el("td", { class: "progress", text: progressText(s.progress) }),
      el("td", { text: when(s.created_at) }),
      el("td", { text: ago(s.last_activity) }),
      el("td", {}, statusBadge(s)));
    return row;
  }));
  document.getElementById("no-sessions").hidden = o.sessions.length > 0;
  const cells = document.querySelector("#balance tbody");
  cells.replaceChildren(...o.balance.map((c) =>
    el("tr", { "data-cell": String(c.cell), class: c.cell === o.next_cell ? "next" : null },
      el("td", { text: String(c.cell) + (c.cell === o.next_cell ? " (next)" : "") }),
      el("td", { text: c.scene }),
      el("td", { text: c.instruction }),
      el("td", { text: c.order.join(" → ") }),
      el("td", { class: "participants", text: String(c.participants) }),
      el("td", { class: "voided", text: String(c.voided) }))));
  document.getElementById("status").textContent = `updated ${clock(new Date().toISOString())} UTC`;
}

async function refreshOverview() {
  try {
    state.overview = await api.overview();
    renderOverview();
    state.ready = true;
  } catch (e) {
    showError(e);
  }
  setTimeout(refreshOverview, OVERVIEW_EVERY_MS);
}

// ---- one session, live ---------------------------------------------------------------------

function select(token) {
  if (state.selected === token) return;
  state.selected = token;
  state.live = null;
  state.drawn = null;
  scene = null;
  buildDetail();
  renderOverview();
  refreshLive();
}

// The panel's fixed parts; the changing ones are filled by renderLive.
function buildDetail() {
  const detail = document.getElementById("detail");
  detail.replaceChildren(
    el("section", { class: "card" },
      el("h2", { id: "live-title" }),
      el("dl", { class: "facts", id: "facts" })),
    el("section", { class: "card" },
      el("h3", {}, el("span", { class: "live-dot" }), "Live"),
      el("canvas", { id: "live-scene", class: "live-scene", "aria-label": "The participant's scene: the plan, the correction being rated, the cup where they last dragged it" }),
      el("p", { class: "note", id: "live-at" }),
      el("ul", { id: "events" })),
    el("section", { class: "card", id: "void-card" }),
    el("section", { class: "card" },
      el("h3", { text: "Notes" }),
      el("ul", { id: "notes" }),
      el("textarea", { id: "note-text", rows: "3", maxlength: "2000", placeholder: "A note on this session (kept with a time; notes are never changed or deleted)" }),
      el("div", { class: "buttons" }, el("button", { id: "add-note", onclick: addNote }, "Add note"))));
}

// The void or restore form, rebuilt only when the session's voided state changes.
function buildVoidCard(voided) {
  const card = document.getElementById("void-card");
  card.dataset.voided = voided ? "yes" : "no";
  if (voided) {
    card.replaceChildren(
      el("h3", { text: "Voided" }),
      el("p", { class: "note", text: "A voided session stays in the database but counts in neither the balance nor the analysis. Restore it if it was voided by mistake." }),
      el("textarea", { id: "restore-reason", rows: "2", maxlength: "500", placeholder: "Why restore it (required)" }),
      el("div", { class: "buttons" }, el("button", { id: "restore", onclick: () => setVoided(false) }, "Restore this session")));
  } else {
    card.replaceChildren(
      el("h3", { text: "Void this session" }),
      el("p", { class: "note", text: "For a test run, an aborted session or a participant who did not follow the protocol: it stays in the database, leaves the balance (the next participant may get its cell) and the analysis." }),
      el("textarea", { id: "void-reason", rows: "2", maxlength: "500", placeholder: "Why (required), e.g. \"test run\", \"left after part 1\"" }),
      el("div", { class: "buttons" }, el("button", { id: "void", class: "danger", onclick: () => setVoided(true) }, "Void this session")));
  }
}

function fact(name, value) {
  return [el("dt", { text: name }), el("dd", { text: value })];
}

function renderLive() {
  const live = state.live;
  if (!live || live.session.token !== state.selected) return;
  const s = live.session;
  const title = document.getElementById("live-title");
  title.replaceChildren(el("span", { text: s.participant + " " }), statusBadge(s));
  document.getElementById("facts").replaceChildren(
    ...fact("Phase", PHASES[s.progress.phase] || s.progress.phase),
    ...fact("Part", s.progress.practice ? `practice round (then ${s.progress.parts} parts)` : `${s.progress.part} of ${s.progress.parts}`),
    ...fact("Corrections", `${s.progress.corrections} in this part`),
    ...fact("Cell", s.cell === null ? "-" : String(s.cell)),
    ...fact("Scene", s.scene),
    ...fact("Instruction", s.instruction || ""),
    ...fact("Order", s.order.join(" → ")),
    ...fact("Started", `${when(s.created_at)} UTC`),
    ...fact("Finished", s.finished_at ? `${when(s.finished_at)} UTC` : "not yet"),
    ...fact("Last activity", `${ago(s.last_activity)}`),
    ...(s.voided ? fact("Voided", `${when(s.voided.at)} UTC: ${s.voided.reason}`) : []),
    ...fact("Session", s.token));
  document.getElementById("live-at").textContent = `Refreshed every second; last at ${clock(state.liveAt)} UTC. Newest first.`;
  document.getElementById("events").replaceChildren(...live.events.map((e) => {
    const where = [e.practice ? "practice" : e.part ? `part ${e.part}` : "", e.correction ? `correction ${e.correction}` : ""].filter(Boolean).join(", ");
    return el("li", { class: "event" },
      el("time", { text: clock(e.at) }),
      el("span", { text: [e.kind, where, e.detail].filter(Boolean).join(" · ") }));
  }));
  document.getElementById("notes").replaceChildren(...live.notes.map((n) =>
    el("li", { class: n.kind },
      el("time", { text: `${when(n.created_at)} UTC${n.kind === "note" ? "" : n.kind === "void" ? " · voided" : " · restored"}` }),
      document.createTextNode(n.text))));
  const card = document.getElementById("void-card");
  if (card.dataset.voided !== (s.voided ? "yes" : "no")) buildVoidCard(!!s.voided);
}

let liveTimer = null;
let scene = null;

// Redraws the 3D view when the session moved on: its progress, its latest activity or drag.
async function drawScene() {
  const live = state.live;
  const canvas = document.getElementById("live-scene");
  if (!live || !canvas || canvas.hidden) return;
  const s = live.session;
  const key = JSON.stringify([s.token, s.progress, s.last_activity, live.drag && live.drag.at]);
  if (state.drawn && state.drawn.key === key) return;
  try {
    if (!scene) scene = new LiveScene(canvas);
  } catch {
    canvas.hidden = true; // no WebGL: the events say it all
    return;
  }
  const view = await api.participantView(s.token);
  if (s.token !== state.selected) return;
  const p = s.progress;
  const drag = live.drag;
  const current = drag && p.phase === "correct" && drag.part === p.part && drag.correction === p.corrections + 1;
  scene.draw(view, current ? drag : null);
  state.drawn = { key, phase: view.phase, drag: current ? drag : null };
}

async function refreshLive() {
  clearTimeout(liveTimer);
  const token = state.selected;
  if (!token) return;
  try {
    const live = await api.live(token);
    if (token !== state.selected) return;
    state.live = live;
    state.liveAt = new Date().toISOString();
    renderLive();
    await drawScene();
  } catch (e) {
    showError(e);
  }
  liveTimer = setTimeout(refreshLive, LIVE_EVERY_MS);
}

// Runs `action` (a call answering the session's live view), then redraws. While it runs the
// panel's buttons are disabled, so a second click waits visibly instead of being dropped; the
// overview is refreshed afterwards without holding them.
async function act(action) {
  if (state.busy) return false;
  setBusy(true);
  let ok = false;
  try {
    state.live = await action();
    state.liveAt = new Date().toISOString();
    showError(null);
    renderLive();
    ok = true;
  } catch (e) {
    showError(e);
  } finally {
    setBusy(false);
  }
  if (ok) api.overview().then((o) => { state.overview = o; renderOverview(); }, showError);
  return ok;
}

function setBusy(busy) {
  state.busy = busy;
  for (const id of ["void", "restore", "add-note"]) {
    const button = document.getElementById(id);
    if (button) button.disabled = busy;
  }
}

// Empties a text box after its text was sent, unless the experimenter has typed on meanwhile.
function clearIfUnchanged(box, sent) {
  if (box.isConnected && box.value === sent) box.value = "";
}

async function setVoided(voiding) {
  const box = document.getElementById(voiding ? "void-reason" : "restore-reason");
  const token = state.selected;
  const reason = box.value;
  if (await act(() => (voiding ? api.void(token, reason) : api.restore(token, reason)))) clearIfUnchanged(box, reason);
}

async function addNote() {
  const box = document.getElementById("note-text");
  const token = state.selected;
  const text = box.value;
  if (await act(() => api.note(token, text))) clearIfUnchanged(box, text);
}

refreshOverview();
