// The studio page: loads a session, draws the scene, lets the person pick a waypoint and drag
// the cup (or move joints), shows the extrapolated trajectory live, commits corrections and
// collects the study's ratings. Its state is exposed as window.amendState for tests.

import { ACCESS_MESSAGE, api, onDenied } from "./api.js";
import { OrbitCamera, intersectPlane } from "./camera.js";
import { vec3 } from "./math.js";
import { beliefBars, button, card, el, likert, startScreen, weightBars } from "./panels.js";
import { Renderer } from "./renderer.js";

const COLORS = {
  table: [0.85, 0.78, 0.65, 1],
  tableEdge: [0.7, 0.62, 0.5, 1],
  laptop: [0.25, 0.28, 0.33, 1],
  laptopZone: [0.86, 0.3, 0.24, 1],
  object: [0.55, 0.6, 0.68, 1],
  human: [0.9, 0.72, 0.55, 0.5],
  base: [0.22, 0.24, 0.28, 1],
  arm: [0.36, 0.4, 0.46, 1],
  joint: [0.2, 0.22, 0.26, 1],
  plan: [0.16, 0.42, 0.86, 1],
  selected: [1.0, 0.78, 0.1, 1],
  corrected: [0.95, 0.5, 0.1, 1],
  options: [[0.55, 0.27, 0.78, 1], [0.0, 0.6, 0.55, 1]],
  goal: [0.16, 0.62, 0.33, 0.55],
  handle: [1.0, 0.78, 0.1, 0.28],
  cup: [0.97, 0.97, 0.96, 1],
  grid: [0.72, 0.75, 0.8, 1],
};
const ANIMATION_MS = 2200;
const HANDLE_PIXELS = 30;

const canvas = document.getElementById("scene");
const panel = document.getElementById("panel");
const statusLine = document.getElementById("status");
const hint = document.getElementById("hint");
const toast = document.getElementById("toast");
const start = document.getElementById("start");
const legend = document.getElementById("legend");

// Everything a test needs to see what the page shows.
const amendState = {
  ready: false,
  token: null,
  mode: null,
  phase: null,
  iteration: 0,
  block: null,
  selected: null,
  busy: false,
  animating: false,
  plan: null,
  drawn: null,
  preview: null,
  belief: null,
  query: null,
  error: null,
  locked: false,
  frames: 0,
  latencies: { drag: [], dragServer: [], commit: [], commitPlan: [] },
};
window.amendState = amendState;

let renderer;
let camera = new OrbitCamera();
let view = null;
let selected = null;
let preview = null;
let norm = null;
let ask = false;
let animation = null;
let showGoal = false;
let pointer = null;
let inflight = false;
let pendingDrag = null;
let commitClock = null;
let ratings = {};
let statements = [];
let scheduled = false;

function schedule() {
  if (!scheduled) {
    scheduled = true;
    requestAnimationFrame(frame);
  }
}

function say(text, isError = false) {
  toast.textContent = text;
  toast.className = isError ? "error" : "";
  toast.hidden = !text;
  if (isError) amendState.error = text;
  clearTimeout(say.timer);
  if (text) say.timer = setTimeout(() => (toast.hidden = true), isError ? 5000 : 2500);
}

function busy(flag) {
  amendState.busy = flag || inflight;
}

// ---- drawing -------------------------------------------------------------------------

function waypointPose(path, t) {
  return path.poses[t * path.substeps];
}

function currentArm(now) {
  if (animation) {
    // A frame's time can precede the animation's start (it is when the frame began).
    const s = Math.min(1, Math.max(0, (now - animation.start) / ANIMATION_MS));
    const poses = animation.path.poses;
    const k = Math.min(poses.length - 1, Math.round(s * (poses.length - 1)));
    if (s >= 1) {
      // The last frame of the animation; the next shows the arm at the selected waypoint.
      animation = null;
      refreshControls();
      schedule();
    }
    return poses[k];
  }
  if (preview) return preview.pose;
  if (view.phase === "goal" && view.goal) return waypointPose(view.goal, view.goal.tips.length - 1);
  return waypointPose(view.plan, selected);
}

function drawScene(now) {
  const r = renderer;
  const table = view.scene.boxes[0];
  const top = table.centre[2] + table.half_extents[2];
  const floor = top - 0.75;
  r.grid(table.centre[0], table.centre[1], floor, 2.0, COLORS.grid);
  for (const b of view.scene.boxes) {
    if (b.label === "table") {
      r.box(b.centre, b.half_extents, COLORS.table);
      const [hx, hy] = b.half_extents;
      for (const sx of [-1, 1]) for (const sy of [-1, 1]) {
        const x = b.centre[0] + sx * (hx - 0.04), y = b.centre[1] + sy * (hy - 0.04);
        const zTop = b.centre[2] - b.half_extents[2];
        r.box([x, y, (zTop + floor) / 2], [0.025, 0.025, (zTop - floor) / 2], COLORS.tableEdge);
      }
    } else if (b.label === "laptop") {
      r.box(b.centre, b.half_extents, COLORS.laptop);
      if (b.radius) r.disc(b.centre[0], b.centre[1], top + 0.001, b.radius, COLORS.laptopZone, true);
    } else {
      r.box(b.centre, b.half_extents, COLORS.object);
    }
  }
  if (view.scene.human) {
    const h = view.scene.human;
    r.capsule([h[0], h[1], h[2]], [h[3], h[4], h[5]], h[6], COLORS.human);
  }
  const base = view.scene.base;
  r.cylinder([base[0], base[1], base[2]], [base[3], base[4], base[5]], base[6], COLORS.base, "cup");

  const goalShown = view.goal && (showGoal || view.phase === "goal");
  if (goalShown) r.path(view.goal.tips, 0.007, COLORS.goal, 0.012);
  const planShown = view.phase !== "goal";
  if (planShown) {
    r.path(view.plan.tips, 0.008, COLORS.plan, 0.014);
    if (selected !== null && view.phase === "correct") r.sphere(view.plan.tips[selected], 0.022, COLORS.selected);
  }
  const asking = view.phase === "ask" && view.query;
  const corrected = asking ? null : preview ? { tips: preview.tips, waypoints: preview.corrected.waypoints } : view.corrected;
  if (corrected && planShown) r.path(corrected.tips, 0.008, COLORS.corrected, 0.012);
  if (asking) {
    // The first wider, beneath: where the two coincide, both stay visible.
    view.query.options.forEach((option, k) => r.path(option.tips, k === 0 ? 0.012 : 0.006, COLORS.options[k], k === 0 ? 0.016 : 0.01));
    r.sphere(view.query.options[0].tips[view.query.waypoint], 0.02, COLORS.selected);
  }

  const arm = currentArm(now);
  r.arm(arm, COLORS.arm, COLORS.joint);
  r.cup(arm.tip, arm.cup_axis, COLORS.cup);
  const draggable = view.phase === "correct" && !animation;
  if (draggable) r.sphere(arm.tip, pointer?.kind === "cup" ? 0.075 : 0.065, COLORS.handle);
  return { corrected, arm, planShown };
}

// Page coordinates of world point p, given the canvas's bounding rectangle.
function screenOf(rect, p) {
  const [x, y] = camera.project(p);
  return [rect.left + x, rect.top + y];
}

function frame(now) {
  scheduled = false;
  if (!view) return;
  camera.resize(canvas.clientWidth, canvas.clientHeight);
  renderer.begin(camera);
  const planDrawn = view.plan;
  const { corrected, arm, planShown } = drawScene(now);
  renderer.end();
  const measuring = (preview && !preview.drawnAt) || (commitClock && commitClock.view === view);
  if (measuring) renderer.gl.finish();
  const drawnAt = performance.now();
  const rect = canvas.getBoundingClientRect();
  amendState.frames += 1;
  amendState.drawn = {
    phase: view.phase,
    plan: planShown ? planDrawn.tips : null,
    planWaypoints: planShown ? planDrawn.waypoints : null,
    corrected: corrected ? corrected.tips : null,
    correctedWaypoints: corrected ? corrected.waypoints : null,
    preview: preview ? preview.preview : null,
    options: view.phase === "ask" && view.query ? view.query.options.map((o) => o.tips) : null,
    selected,
    cup: arm.tip,
    cupScreen: screenOf(rect, arm.tip),
    waypointScreens: view.plan.tips.map((tip) => screenOf(rect, tip)),
  };
  amendState.ready = true;
  amendState.animating = Boolean(animation) || scheduled;
  if (preview && !preview.drawnAt) {
    preview.drawnAt = drawnAt;
    const ms = drawnAt - preview.clock;
    amendState.latencies.drag.push(ms);
    amendState.latencies.dragServer.push(preview.server_ms.total);
    api.timing(view.token, "drag", ms).catch(() => {});
  }
  if (commitClock && commitClock.view === view) {
    const ms = drawnAt - commitClock.start;
    amendState.latencies.commit.push(ms);
    amendState.latencies.commitPlan.push(view.plan_ms ?? 0);
    commitClock = null;
    api.timing(view.token, "commit", ms).catch(() => {});
  }
  if (animation) schedule();
}

// ---- session -----------------------------------------------------------------------

function setView(next, animate) {
  const blockChanged = !view || view.block.position !== next.block.position;
  view = next;
  amendState.token = view.token;
  amendState.mode = view.mode;
  amendState.phase = view.phase;
  amendState.iteration = view.iteration;
  amendState.block = { position: view.block.position, label: view.block.label, count: view.block.count };
  amendState.plan = view.plan.waypoints;
  amendState.belief = view.belief ? JSON.parse(JSON.stringify(view.belief)) : null;
  amendState.query = view.query
    ? { correction: view.query.correction, waypoint: view.query.waypoint, norms: view.query.norms, options: view.query.options.map((o) => o.waypoints) }
    : null;
  const n = view.plan.tips.length;
  if (selected === null || selected > n - 2 || blockChanged) selected = Math.floor(n / 2);
  amendState.selected = selected;
  if (view.norms && !norm) norm = view.norms[0];
  preview = null;
  amendState.preview = null;
  if (animate) {
    const path = view.phase === "goal" && view.goal ? view.goal : view.plan;
    animation = { path, start: performance.now() };
    amendState.animating = true;
  }
  const url = new URL(window.location.href);
  url.searchParams.set("session", view.token);
  window.history.replaceState(null, "", url);
  renderStatus();
  renderPanel();
  schedule();
}

async function run(action, message) {
  busy(true);
  try {
    return await action();
  } catch (e) {
    say(`${message}: ${e.message}`, true);
    return null;
  } finally {
    busy(false);
  }
}

async function openSession(token) {
  const next = await run(() => api.load(token), "Could not load the session");
  if (next) {
    start.hidden = true;
    setView(next, true);
  }
}

async function showStart() {
  const sessions = (await run(() => api.sessions(), "Could not list sessions")) || [];
  if (amendState.locked) return;
  start.replaceChildren(
    startScreen(sessions, {
      explore: async () => {
        const next = await run(() => api.create("explore"), "Could not start");
        if (next) { start.hidden = true; setView(next, true); }
      },
      study: async (label) => {
        const next = await run(() => api.create("study", label), "Could not start the session");
        if (next) { start.hidden = true; setView(next, true); }
      },
      resume: openSession,
    }),
  );
  start.hidden = false;
  amendState.ready = true;
}

// ---- dragging ------------------------------------------------------------------------

function dragRequest(extra) {
  const request = { waypoint: selected, ...extra };
  if (view.mode === "explore") request.norm = norm;
  return request;
}

function sendDrag(request, clock) {
  if (inflight) {
    pendingDrag = { request, clock };
    return;
  }
  inflight = true;
  busy(true);
  api
    .drag(view.token, request)
    .then((answer) => {
      if (answer.waypoint !== selected || view.phase !== "correct") return;
      preview = { ...answer, clock };
      amendState.preview = { id: answer.preview, waypoint: answer.waypoint, q: answer.q, server_ms: answer.server_ms };
      hint.textContent = answer.orientation_kept ? "" : "The cup tilts here: the arm cannot keep it level at that spot.";
      refreshControls();
      schedule();
    })
    .catch((e) => say(e.message, true))
    .finally(() => {
      inflight = false;
      busy(false);
      if (pendingDrag) {
        const next = pendingDrag;
        pendingDrag = null;
        sendDrag(next.request, next.clock);
      }
    });
}

function selectWaypoint(t) {
  const n = view.plan.tips.length;
  selected = Math.max(1, Math.min(n - 2, t));
  amendState.selected = selected;
  preview = null;
  amendState.preview = null;
  hint.textContent = "";
  refreshControls();
  schedule();
}

function canvasPoint(e) {
  const rect = canvas.getBoundingClientRect();
  return [e.clientX - rect.left, e.clientY - rect.top];
}

function cupPosition() {
  return preview ? preview.pose.tip : view.plan.tips[selected];
}

canvas.addEventListener("pointerdown", (e) => {
  if (!view) return;
  const [x, y] = canvasPoint(e);
  const moved = { x, y, startX: x, startY: y, id: e.pointerId, kind: "orbit" };
  if (view.phase === "correct" && !animation && e.button === 0) {
    const cup = cupPosition();
    const [cx, cy] = camera.project(cup);
    if (Math.hypot(cx - x, cy - y) < HANDLE_PIXELS) {
      const eye = camera.eye();
      const forward = vec3.normalize(vec3.sub(cup, eye));
      const normal = e.shiftKey ? vec3.normalize([forward[0], forward[1], 0]) : [0, 0, 1];
      const hit = intersectPlane(camera.ray(x, y), cup, normal);
      if (hit) Object.assign(moved, { kind: "cup", normal, origin: cup, offset: vec3.sub(cup, hit) });
    }
  }
  if (moved.kind === "orbit" && (e.button === 2 || e.shiftKey)) moved.kind = "pan";
  pointer = moved;
  canvas.setPointerCapture(e.pointerId);
  schedule();
});

canvas.addEventListener("pointermove", (e) => {
  if (!pointer || e.pointerId !== pointer.id) return;
  const [x, y] = canvasPoint(e);
  const dx = x - pointer.x, dy = y - pointer.y;
  pointer.x = x;
  pointer.y = y;
  if (pointer.kind === "cup") {
    const hit = intersectPlane(camera.ray(x, y), pointer.origin, pointer.normal);
    if (!hit) return;
    const target = vec3.add(hit, pointer.offset);
    sendDrag(dragRequest({ cup: target }), performance.now());
  } else if (pointer.kind === "pan") {
    camera.pan(dx, dy);
    schedule();
  } else {
    camera.orbit(dx, dy);
    schedule();
  }
});

function endPointer(e) {
  if (!pointer || e.pointerId !== pointer.id) return;
  const [x, y] = canvasPoint(e);
  // A click (a press that did not move) picks the nearest waypoint dot, also when it landed
  // on the cup's handle: a dot next to the selected one lies within the handle.
  const click = Math.hypot(x - pointer.startX, y - pointer.startY) < 4;
  if (click && view.phase === "correct" && !animation) {
    let best = null;
    view.plan.tips.forEach((tip, t) => {
      if (t === 0 || t === view.plan.tips.length - 1) return;
      const [sx, sy] = camera.project(tip);
      const d = Math.hypot(sx - x, sy - y);
      if (d < 16 && (!best || d < best.d)) best = { t, d };
    });
    if (best && !(pointer.kind === "cup" && best.t === selected)) selectWaypoint(best.t);
  }
  pointer = null;
  schedule();
}
canvas.addEventListener("pointerup", endPointer);
canvas.addEventListener("pointercancel", endPointer);
canvas.addEventListener("contextmenu", (e) => e.preventDefault());
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  camera.zoom(Math.exp(e.deltaY * 0.001));
  schedule();
}, { passive: false });
window.addEventListener("resize", schedule);

// ---- actions -------------------------------------------------------------------------

async function commit() {
  if (!preview) return;
  const request = { waypoint: preview.waypoint, q: preview.q };
  if (view.mode === "explore") {
    request.norm = norm;
    if (norm.startsWith("adaptive") && ask) request.ask = true;
  }
  const startClock = performance.now();
  const next = await run(() => api.correct(view.token, request), "The correction failed");
  if (next) {
    ratings = {};
    setView(next, true);
    commitClock = { start: startClock, view };
  }
}

async function act(call, message) {
  const next = await run(call, message);
  if (next) setView(next, true);
}

// ---- panel ---------------------------------------------------------------------------

// Updates the correction controls in place (rebuilding them would drop a slider mid-drag).
function refreshControls() {
  const correct = document.getElementById("correct");
  if (correct) correct.disabled = !preview || Boolean(animation);
  const slider = document.getElementById("waypoint");
  if (slider && document.activeElement !== slider) slider.value = String(selected);
  const output = document.getElementById("waypoint-output");
  if (output) output.textContent = `${selected} / ${view.plan.tips.length - 1}`;
  if (selected === null) return;
  const q = preview ? preview.q : view.plan.waypoints[selected];
  const base = view.plan.waypoints[selected];
  view.scene.joints.forEach((joint, j) => {
    const input = document.getElementById(`joint-${j + 1}`);
    if (!input || document.activeElement === input) return;
    const [lo, hi] = joint.limits || [base[j] - Math.PI, base[j] + Math.PI];
    input.min = String(lo);
    input.max = String(hi);
    input.value = String(q[j]);
  });
}

function renderStatus() {
  const parts = [];
  if (view.mode === "study") {
    parts.push(`Participant ${view.participant}`);
    parts.push(`Method ${view.block.label} (part ${view.block.position + 1} of ${view.block.count})`);
    if (view.phase === "correct" || view.phase === "rate" || view.phase === "ask") {
      parts.push(`correction ${Math.min(view.iteration + (view.phase === "correct" ? 1 : 0), view.max_corrections)} of ${view.max_corrections}`);
    }
  } else {
    parts.push(`Exploring · ${view.scene.name}`);
    parts.push(`${view.iteration} correction${view.iteration === 1 ? "" : "s"}`);
  }
  statusLine.textContent = parts.join(" · ");
}

function waypointControls() {
  const n = view.plan.tips.length;
  const slider = el("input", {
    type: "range", id: "waypoint", min: "1", max: String(n - 2), value: String(selected),
    oninput: (e) => selectWaypoint(Number(e.target.value)),
  });
  const q = preview ? preview.q : view.plan.waypoints[selected];
  const base = view.plan.waypoints[selected];
  const joints = view.scene.joints.map((joint, j) => {
    const [lo, hi] = joint.limits || [base[j] - Math.PI, base[j] + Math.PI];
    return el("label", { class: "joint" },
      el("span", { text: `J${j + 1}` }),
      el("input", {
        type: "range", id: `joint-${j + 1}`, min: String(lo), max: String(hi), step: "0.005", value: String(q[j]),
        oninput: (e) => {
          const next = (preview ? preview.q : view.plan.waypoints[selected]).slice();
          next[j] = Number(e.target.value);
          sendDrag(dragRequest({ q: next }), performance.now());
        },
      }));
  });
  return el("div", {},
    el("label", { class: "row", for: "waypoint" }, el("span", { text: "Waypoint" }), slider, el("output", { id: "waypoint-output", text: `${selected} / ${n - 1}` })),
    el("p", { class: "note", text: "Click a dot on the blue path, or use the slider. Drag the cup to move it over the table; hold Shift to move it up or down." }),
    el("details", { id: "joints" }, el("summary", { text: "Joint sliders" }), ...joints));
}

function normChooser() {
  return el("fieldset", { class: "norms" },
    el("legend", { text: "Interpret the correction with" }),
    ...view.norms.map((name) =>
      el("label", {},
        el("input", {
          type: "radio", name: "norm", id: `norm-${name.replace(":", "-")}`, value: name, checked: name === norm,
          onchange: () => {
            norm = name;
            const box = document.getElementById("ask-row");
            if (box) box.hidden = !norm.startsWith("adaptive");
            if (preview) sendDrag(dragRequest({ q: preview.q }), performance.now());
          },
        }),
        el("span", { text: name }))),
    view.norms.some((n) => n.startsWith("adaptive"))
      ? el("label", { class: "ask", id: "ask-row", hidden: !norm.startsWith("adaptive") },
        el("input", { type: "checkbox", id: "ask", checked: ask, onchange: (e) => { ask = e.target.checked; } }),
        el("span", { text: "After Correct, ask me which interpretation I meant" }))
      : null);
}

// "Which one did you mean?": the two interpretations, drawn in their colours, as buttons.
function queryCard() {
  const q = view.query;
  const names = ["Purple", "Teal"];
  const options = q.options.map((_, k) =>
    button(`answer-${k}`, null, () => act(() => api.answer(view.token, k), "Could not save the answer")));
  options.forEach((b, k) => {
    b.append(el("i", { class: `swatch option-${k}` }),
      el("span", { text: q.norms ? `${names[k]} (${q.norms[k]})` : names[k] }));
  });
  return card("Which one did you mean?",
    el("p", { text: `Two ways to read your correction ${q.correction}: both pass through the point you moved the cup to. Which is the motion you meant?` }),
    el("div", { class: "options" }, ...options));
}

function renderPanel() {
  if (!view) return;
  const parts = [card(null, el("p", { class: "task", text: view.text.task }))];
  const phase = view.phase;
  if (phase === "goal") {
    parts.push(card("The goal",
      el("p", { text: view.text.goal }),
      el("div", { class: "buttons" },
        button("replay", "Replay", () => { animation = { path: view.goal, start: performance.now() }; amendState.animating = true; schedule(); }),
        button("begin", "Start teaching", () => act(() => api.begin(view.token), "Could not start"), true))));
  } else if (phase === "correct") {
    const title = view.mode === "study" ? `Correction ${view.iteration + 1} of ${view.max_corrections}` : "Correct the robot";
    const body = [];
    if (view.text.instruction) body.push(el("p", { class: "instruction", text: view.text.instruction }));
    body.push(waypointControls());
    if (view.norms) body.push(normChooser());
    body.push(el("div", { class: "buttons" },
      button("correct", "Correct", commit, true, !preview || Boolean(animation)),
      view.mode === "study" ? button("stop", "It's right now", () => act(() => api.stop(view.token), "Could not stop")) : null,
      view.goal ? button("show-goal", showGoal ? "Hide goal" : "Show goal", () => { showGoal = !showGoal; renderPanel(); schedule(); }) : null));
    parts.push(card(title, ...body));
  } else if (phase === "rate") {
    const [first, second] = view.text.ratings;
    const anchors = [view.text.disagree, view.text.agree];
    const submit = button("submit-ratings", "Submit", () =>
      act(() => api.ratings(view.token, ratings.corrected, ratings.planned), "Could not save the ratings"), true, !(ratings.corrected && ratings.planned));
    const change = (key) => (v) => { ratings[key] = v; submit.disabled = !(ratings.corrected && ratings.planned); };
    parts.push(card("Rate this correction",
      el("p", { class: "note", text: "Orange: the corrected trajectory. Blue: the robot's new plan." }),
      likert("rating-corrected", first, view.scale, anchors, change("corrected")),
      likert("rating-planned", second, view.scale, anchors, change("planned")),
      el("div", { class: "buttons" }, submit)));
  } else if (phase === "ask") {
    parts.push(queryCard());
  } else if (phase === "statements") {
    statements = new Array(view.text.statements.length).fill(0);
    const anchors = [view.text.disagree, view.text.agree];
    const submit = button("submit-statements", "Continue", () =>
      act(() => api.statements(view.token, statements), "Could not save the answers"), true, statements.length > 0);
    const items = view.text.statements.map((s, k) =>
      likert(`statement-${k + 1}`, s, view.scale, anchors, (v) => { statements[k] = v; submit.disabled = statements.some((a) => !a); }));
    parts.push(card(`Method ${view.block.label}: your impressions`, ...items, el("div", { class: "buttons" }, submit)));
  } else if (phase === "done") {
    parts.push(card("Thank you", el("p", { text: "The session is complete. Please tell the experimenter." })));
  }
  if (view.weights) parts.push(weightBars(view.weights));
  if (view.belief) parts.push(beliefBars(view.belief));
  if (view.score) {
    parts.push(card(null, el("p", { class: "note", id: "score", text: `Cost of the plan by the taught weights: ${view.score.normalized_cost.toFixed(3)} (goal 0, straight line 1)` })));
  }
  panel.replaceChildren(...parts);
  legend.hidden = false;
  document.getElementById("legend-options").hidden = phase !== "ask";
  amendState.phase = view.phase;
}

// ---- start ---------------------------------------------------------------------------

// The server refused a call for want of the access code (the browser lost the cookie the
// printed link set, or the studio restarted with a new code): say so in place of the page.
function locked() {
  amendState.locked = true;
  amendState.error = ACCESS_MESSAGE;
  start.replaceChildren(
    el("div", { class: "start-card", id: "locked" },
      el("h1", {}, "amend ", el("span", { text: "studio" })),
      el("p", { class: "lead", text: ACCESS_MESSAGE }),
      el("p", { text: "Please ask the experimenter to open that link in this browser again. It ends in ?token= followed by the code." })));
  start.hidden = false;
  amendState.ready = true;
}

function boot() {
  onDenied(locked);
  // The link's access code is in the cookie now: keep it off the address bar.
  const address = new URL(window.location.href);
  if (address.searchParams.has("token")) {
    address.searchParams.delete("token");
    window.history.replaceState(null, "", address);
  }
  try {
    renderer = new Renderer(canvas);
  } catch (e) {
    panel.replaceChildren(card("This page needs WebGL", el("p", { text: e.message })));
    amendState.error = e.message;
    return;
  }
  const token = new URL(window.location.href).searchParams.get("session");
  if (token) openSession(token);
  else showStart();
}

boot();
