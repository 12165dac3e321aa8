// The studio page: loads a session, draws the scene, lets the person pick a waypoint and drag
// the cup (or move joints), shows the extrapolated trajectory live, commits corrections and
// collects the study's ratings. Its state is exposed as window.amendState for tests.
//
// Placing the cup precisely: the cup and the paths cast shadows on the table with lines down
// to them; top and side views are a button away, and while the cup is dragged a small top
// (or side) view shows in a corner; the cup moves along the table or straight up and down (a
// toggle over the view; Shift switches while held, also mid-drag); the arm turns translucent
// while a correction is in progress; the cup is labelled with its waypoint and height, and the
// dot a click would pick is ringed. A press is a click only if it never came CLICK_PIXELS or
// more from where it began: anything else is a drag, wherever it is released.
//
// A participant's whole session: the consent and demographics first (the protocol's, over the
// page until given); where they are ("Part 1 of 2 · correction 3 of 5") on one
// line in the bar; a failed action said in plain words (messages.js) over everything on the
// page, screens included, until the action succeeds; a banner while the server does not
// answer (api.js tries again by itself); and a question before "It's right now" when the part
// has no correction yet.

import { ACCESS_MESSAGE, api, onConnection, onDenied } from "./api.js";
import { OrbitCamera, TOP_PITCH, closestOnVertical, intersectPlane } from "./camera.js";
import { vec3 } from "./math.js";
import { CONNECTION_LOST, ZERO_CORRECTIONS, plainMessage } from "./messages.js";
import { dropLines, pathShadow } from "./meshes.js";
import { beliefBars, button, card, el, intakeScreen, likert, startScreen, weightBars } from "./panels.js";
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
  drop: [0.86, 0.6, 0.05, 1],
  cupShadow: [0.12, 0.12, 0.14, 0.28],
  hover: [0.12, 0.15, 0.19, 1],
};
const ANIMATION_MS = 2200;
const HANDLE_PIXELS = 30;
// A press that never comes this far from where it began is a click; any other is a drag.
const CLICK_PIXELS = 4;
// A click picks the nearest dot within this distance.
const PICK_PIXELS = 16;
// Shadows lie this far above the surface they fall on (drawn over the laptop's zone ring).
const SHADOW_LIFT = 0.002;
// The table's legs stand on a floor this far below its top.
const FLOOR_DEPTH = 0.75;

const canvas = document.getElementById("scene");
const panel = document.getElementById("panel");
const statusLine = document.getElementById("status");
const progressLine = document.getElementById("progress");
const message = document.getElementById("message");
const messageText = document.getElementById("message-text");
const connectionBanner = document.getElementById("connection");
const confirmBox = document.getElementById("confirm");
const hint = document.getElementById("hint");
const toast = document.getElementById("toast");
const start = document.getElementById("start");
const legend = document.getElementById("legend");
const overlayTop = document.getElementById("overlay-top");
const toolbar = document.getElementById("toolbar");
const planeGroup = document.getElementById("plane-group");
const insetFrame = document.getElementById("inset");
const insetCaption = document.getElementById("inset-caption");
const cupLabel = document.getElementById("cup-label");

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
  errorDetail: null,
  errorAction: null,
  connected: true,
  confirming: null,
  progress: null,
  maxCorrections: null,
  intake: false,
  locked: false,
  frames: 0,
  camera: null,
  dragPlane: "table",
  dragTarget: null,
  // The page's latencies, ms: a move to its answer drawn (and presented: the next animation
  // frame), its server time; Correct to the new plan drawn (and presented), its planning time.
  latencies: { drag: [], dragPresented: [], dragServer: [], commit: [], commitPresented: [], commitPlan: [] },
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
// Whether a joint slider is held (a drag with the sliders is in progress).
let sliderHeld = false;
let inflight = false;
let pendingDrag = null;
let commitClock = null;
let ratings = {};
let statements = [];
let scheduled = false;
// The drag-plane toggle ("table": along the table; "vertical": straight up and down), and
// whether Shift is held, which switches to the other while held.
let planeSetting = "table";
let shiftHeld = false;
// The dot a click at the pointer would pick (ringed), and the inset's camera while the cup is
// dragged.
let hovered = null;
let insetCamera = null;

// Draws a frame soon. Until it is drawn, amendState.animating says the page is not yet showing
// its state.
function schedule() {
  amendState.animating = true;
  if (!scheduled) {
    scheduled = true;
    requestAnimationFrame(frame);
  }
}

// A note that goes by itself (not an error: those are showError's).
function say(text) {
  toast.textContent = text;
  toast.hidden = !text;
  clearTimeout(say.timer);
  if (text) say.timer = setTimeout(() => (toast.hidden = true), 2500);
}

// Says in plain words that `action` failed (messages.js); stays over everything until an action
// succeeds or the person closes it.
function showError(action, error) {
  showMessage(plainMessage(action, error), action, error.message || String(error));
}

function showMessage(text, action, detail = null) {
  messageText.textContent = text;
  message.hidden = false;
  amendState.error = text;
  amendState.errorDetail = detail;
  amendState.errorAction = action;
}

function clearError() {
  message.hidden = true;
  messageText.textContent = "";
  amendState.error = null;
  amendState.errorDetail = null;
  amendState.errorAction = null;
}

// The server stopped answering (`connected` false) or answers again.
function connectionChanged(connected) {
  amendState.connected = connected;
  connectionBanner.textContent = connected ? "" : CONNECTION_LOST;
  connectionBanner.hidden = connected;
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

function tableTop() {
  const table = view.scene.boxes[0];
  return table.centre[2] + table.half_extents[2];
}

// The highest surface under (x, y): a box's top (the table, the laptop, an object), else the
// floor. Returns its height and its label.
function surfaceAt(x, y) {
  let best = null;
  for (const b of view.scene.boxes) {
    const [cx, cy, cz] = b.centre, [hx, hy, hz] = b.half_extents;
    if (Math.abs(x - cx) <= hx && Math.abs(y - cy) <= hy && (!best || cz + hz > best.z)) best = { z: cz + hz, label: b.label };
  }
  return best || { z: tableTop() - FLOOR_DEPTH, label: "floor" };
}

const surfaceZ = (x, y) => surfaceAt(x, y).z;

// A path's colour on the table: its own, dimmed towards the table's.
function shadowColor(color) {
  return [0, 1, 2].map((k) => 0.85 * (0.42 * color[k] + 0.58 * COLORS.table[k])).concat(1);
}

// The path's shadow on the surfaces below it and, with `drops`, a line from every waypoint
// down to its shadow.
function shadow(points, color, half, drops = true) {
  renderer.flat(pathShadow(points, surfaceZ, half, half * 1.7, SHADOW_LIFT), shadowColor(color));
  if (drops) renderer.flat(dropLines(points, surfaceZ), [color[0], color[1], color[2], 0.4], true);
}

// Whether a correction is in progress: the cup moved and not yet committed, or being dragged.
function correcting() {
  return Boolean(view) && view.phase === "correct" && !animation;
}

function drawScene(now) {
  const r = renderer;
  const table = view.scene.boxes[0];
  const top = tableTop();
  const floor = top - FLOOR_DEPTH;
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

  const shadows = [];
  const goalShown = view.goal && (showGoal || view.phase === "goal");
  if (goalShown) {
    r.path(view.goal.tips, 0.007, COLORS.goal, 0.012);
    shadow(view.goal.tips, COLORS.goal, 0.005, view.phase === "goal");
    shadows.push("goal");
  }
  const planShown = view.phase !== "goal";
  const draggable = correcting();
  if (planShown) {
    r.path(view.plan.tips, 0.008, COLORS.plan, 0.014);
    shadow(view.plan.tips, COLORS.plan, 0.006);
    shadows.push("plan");
    if (selected !== null && view.phase === "correct") r.sphere(view.plan.tips[selected], 0.022, COLORS.selected);
  }
  const asking = view.phase === "ask" && view.query;
  // Under the protocol's preview = "on-release" the interpretation waits for the release.
  const held = preview && previewHeld();
  const corrected = asking || held ? null : preview ? { tips: preview.tips, waypoints: preview.corrected.waypoints } : view.corrected;
  if (corrected && planShown) {
    r.path(corrected.tips, 0.008, COLORS.corrected, 0.012);
    shadow(corrected.tips, COLORS.corrected, 0.006);
    shadows.push("corrected");
  }
  if (asking) {
    // The first wider, beneath: where the two coincide, both stay visible.
    view.query.options.forEach((option, k) => {
      r.path(option.tips, k === 0 ? 0.012 : 0.006, COLORS.options[k], k === 0 ? 0.016 : 0.01);
      shadow(option.tips, COLORS.options[k], k === 0 ? 0.008 : 0.004, false);
      shadows.push(`option-${k}`);
    });
    r.sphere(view.query.options[0].tips[view.query.waypoint], 0.02, COLORS.selected);
  }

  const arm = currentArm(now);
  // Translucent while a correction is in progress, so it hides no part of the paths.
  const ghost = draggable && Boolean(preview || pointer?.kind === "cup");
  r.arm(arm, COLORS.arm, COLORS.joint, ghost);
  r.cup(arm.tip, arm.cup_axis, COLORS.cup);
  // The cup's drop line and shadow on the surface under it.
  const under = surfaceAt(arm.tip[0], arm.tip[1]);
  const bottom = vec3.add(arm.tip, vec3.scale(vec3.normalize(arm.cup_axis), -0.035));
  const foot = [arm.tip[0], arm.tip[1], under.z];
  if (bottom[2] > under.z) r.cylinder(foot, bottom, 0.003, COLORS.drop);
  r.disc(foot[0], foot[1], under.z + 2 * SHADOW_LIFT, 0.04, COLORS.cupShadow, false);
  if (draggable) {
    r.disc(foot[0], foot[1], under.z + 3 * SHADOW_LIFT, 0.046, COLORS.selected, true);
    r.sphere(arm.tip, pointer?.kind === "cup" ? 0.075 : 0.065, COLORS.handle);
    // The waypoint being corrected: from its place on the plan to the cup.
    const from = view.plan.tips[selected];
    if (preview && vec3.length(vec3.sub(arm.tip, from)) > 0.01) r.cylinder(from, arm.tip, 0.002, COLORS.selected);
    if (hovered !== null && pointer === null) r.marker(view.plan.tips[hovered], 0.03, COLORS.hover, camera);
  }
  return { corrected, arm, planShown, ghost, under, foot, shadows, held };
}

// Points the top and side views frame: the table's top (with `table`), the laptop's zone,
// the base, the paths and the cup, and where they drop to.
function framePoints(table) {
  const points = [];
  const top = tableTop();
  for (const b of view.scene.boxes) {
    const [cx, cy] = b.centre;
    if (b.label === "table" && table) for (const sx of [-1, 1]) for (const sy of [-1, 1]) points.push([cx + sx * b.half_extents[0], cy + sy * b.half_extents[1], top]);
    if (b.label === "laptop" && b.radius) for (const sx of [-1, 1]) for (const sy of [-1, 1]) points.push([cx + sx * b.radius, cy + sy * b.radius, top]);
  }
  const base = view.scene.base;
  points.push([base[0], base[1], base[2]], [base[3], base[4], base[5]]);
  const tips = [...view.plan.tips, cupPosition()];
  if (preview) tips.push(...preview.tips);
  if (view.goal && (showGoal || view.phase === "goal")) tips.push(...view.goal.tips);
  for (const p of tips) points.push(p, [p[0], p[1], surfaceZ(p[0], p[1])]);
  return points;
}

// The top and side views look at the path from its far side, towards the robot: the path in
// front of the arm, the start on the right as in the first view.
function presetYaw() {
  const tips = view.plan.tips;
  const cx = tips.reduce((s, p) => s + p[0], 0) / tips.length;
  const cy = tips.reduce((s, p) => s + p[1], 0) / tips.length;
  const base = view.scene.base;
  return Math.atan2(cy - base[1], cx - base[0]);
}

function setPreset(kind) {
  if (!view) return;
  if (kind === "default") camera.reset();
  else {
    camera.fit(framePoints(true), presetYaw(), kind === "top" ? TOP_PITCH : 0, 1.1);
    // Clear of the legend and the toolbar over the view's top.
    const covered = Math.max(0, overlayTop.getBoundingClientRect().bottom - canvas.getBoundingClientRect().top + 6);
    if (covered < camera.height / 2) {
      camera.halfHeight *= camera.height / (camera.height - covered);
      camera.update();
      camera.pan(0, covered / 2);
    }
    camera.preset = kind;
  }
  hovered = null;
  refreshToolbar();
  schedule();
}

// The inset while dragging: from above when the cup moves along the table, from the side when
// it moves up and down, in the direction the main view faces (so the mouse moves the same way
// in both); the other one if the main view already is that one.
function makeInset(mode) {
  let kind = mode === "table" ? "top" : "side";
  if (kind === "top" && camera.pitch > 1.3) kind = "side";
  else if (kind === "side" && Math.abs(camera.pitch) < 0.15) kind = "top";
  // Measured shown; the frame shows it from the cup's first move.
  const hidden = insetFrame.hidden;
  insetFrame.hidden = false;
  const frame = insetFrame.getBoundingClientRect();
  insetFrame.hidden = hidden;
  const inset = new OrbitCamera();
  inset.resize(frame.width - 2, frame.height - 2);
  inset.fit(framePoints(false), camera.yaw, kind === "top" ? TOP_PITCH : 0, 1.25);
  inset.preset = kind;
  return inset;
}

// Page coordinates of world point p, given the canvas's bounding rectangle (or the inset's
// top left and its camera).
function screenOf(rect, p, from = camera) {
  const [x, y] = from.project(p);
  return [rect.left + x, rect.top + y];
}

function frame(now) {
  scheduled = false;
  if (!view) {
    amendState.animating = false;
    return;
  }
  camera.resize(canvas.clientWidth, canvas.clientHeight);
  renderer.begin(camera);
  const planDrawn = view.plan;
  const { corrected, arm, planShown, ghost, under, foot, shadows, held } = drawScene(now);
  renderer.end();
  let inset = null;
  // The inset from the cup's first move to its release (a click on the cup shows none).
  if (pointer?.kind === "cup" && pointer.last && insetCamera) {
    insetFrame.hidden = false;
    insetCaption.textContent = insetCamera.preset === "top" ? "Top view" : "Side view";
    const c = canvas.getBoundingClientRect(), f = insetFrame.getBoundingClientRect();
    const area = { left: f.left - c.left + 1, top: f.top - c.top + 1, width: f.width - 2, height: f.height - 2 };
    insetCamera.resize(area.width, area.height);
    renderer.inset(insetCamera, area);
    inset = { view: insetCamera.preset, rect: [f.left, f.top, f.width, f.height], cup: screenOf({ left: f.left + 1, top: f.top + 1 }, arm.tip, insetCamera) };
  } else {
    insetFrame.hidden = true;
  }
  const measuring = (preview && !preview.drawnAt) || (commitClock && commitClock.view === view);
  if (measuring) renderer.gl.finish();
  const drawnAt = performance.now();
  const rect = canvas.getBoundingClientRect();
  const cupScreen = screenOf(rect, arm.tip);
  const labelled = correcting() && selected !== null;
  cupLabel.hidden = !labelled;
  if (labelled) {
    const height = arm.tip[2] - under.z;
    const where = under.label === "floor" ? "off the table" : `${height.toFixed(2)} m above the ${under.label === "laptop" ? "laptop" : "table"}`;
    if (cupLabel.dataset.text !== `${selected}|${where}`) {
      cupLabel.dataset.text = `${selected}|${where}`;
      cupLabel.replaceChildren(el("b", { text: `Waypoint ${selected}` }), el("span", { text: where }));
    }
    cupLabel.style.left = `${cupScreen[0] - rect.left + 26}px`;
    cupLabel.style.top = `${cupScreen[1] - rect.top - 44}px`;
  }
  refreshToolbar();
  // The legend names what this frame drew, nothing else.
  const legendShown = { plan: planShown, corrected: Boolean(corrected) && planShown, goal: shadows.includes("goal"), zone: view.scene.boxes.some((b) => b.label === "laptop" && b.radius) };
  for (const [key, shown] of Object.entries(legendShown)) document.getElementById(`legend-${key}`).hidden = !shown;
  amendState.legend = Object.keys(legendShown).filter((k) => legendShown[k]);
  amendState.frames += 1;
  amendState.camera = camera.snapshot();
  amendState.dragPlane = dragPlane();
  amendState.drawn = {
    phase: view.phase,
    plan: planShown ? planDrawn.tips : null,
    planWaypoints: planShown ? planDrawn.waypoints : null,
    corrected: corrected ? corrected.tips : null,
    correctedWaypoints: corrected ? corrected.waypoints : null,
    preview: preview ? preview.preview : null,
    previewHeld: Boolean(held),
    options: view.phase === "ask" && view.query ? view.query.options.map((o) => o.tips) : null,
    selected,
    cup: arm.tip,
    cupScreen,
    waypointScreens: view.plan.tips.map((tip) => screenOf(rect, tip)),
    armTranslucent: ghost,
    shadows,
    cupFoot: foot,
    cupFootScreen: screenOf(rect, foot),
    surface: under.label,
    label: labelled ? [...cupLabel.children].map((c) => c.textContent).join(", ") : null,
    hovered: pointer === null && correcting() ? hovered : null,
    inset,
  };
  amendState.ready = true;
  amendState.animating = Boolean(animation) || scheduled;
  // Each latency is sent once the browser has presented the frame: at the next animation
  // frame, which runs after this one reached the screen.
  if (preview && !preview.drawnAt) {
    preview.drawnAt = drawnAt;
    const { clock, preview: id } = preview;
    const ms = drawnAt - clock;
    amendState.latencies.drag.push(ms);
    amendState.latencies.dragServer.push(preview.server_ms.total);
    const token = view.token;
    requestAnimationFrame(() => {
      const presented = Math.max(ms, performance.now() - clock);
      amendState.latencies.dragPresented.push(presented);
      api.timing(token, "drag", ms, presented, id).catch(() => {});
    });
  }
  if (commitClock && commitClock.view === view) {
    const { start } = commitClock;
    const ms = drawnAt - start;
    amendState.latencies.commit.push(ms);
    amendState.latencies.commitPlan.push(view.plan_ms ?? 0);
    commitClock = null;
    const token = view.token;
    requestAnimationFrame(() => {
      const presented = Math.max(ms, performance.now() - start);
      amendState.latencies.commitPresented.push(presented);
      api.timing(token, "commit", ms, presented).catch(() => {});
    });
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
  amendState.maxCorrections = view.max_corrections ?? null;
  const b = view.block;
  amendState.block = { position: b.position, label: b.label, count: b.count, practice: b.practice, part: b.part, parts: b.parts };
  amendState.plan = view.plan.waypoints;
  amendState.belief = view.belief ? JSON.parse(JSON.stringify(view.belief)) : null;
  amendState.query = view.query
    ? { correction: view.query.correction, waypoint: view.query.waypoint, norms: view.query.norms, options: view.query.options.map((o) => o.waypoints) }
    : null;
  const n = view.plan.tips.length;
  if (selected === null || selected > n - 2 || blockChanged) selected = Math.floor(n / 2);
  amendState.selected = selected;
  if (view.norms && !norm) norm = view.norms[0];
  hovered = null;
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
  showIntake();
  schedule();
}

// The consent and demographics over the page while the session waits for them.
function showIntake() {
  amendState.intake = Boolean(view.intake);
  if (!view.intake) {
    if (start.querySelector("#intake")) start.hidden = true;
    return;
  }
  if (start.querySelector("#intake") && !start.hidden) return;
  start.replaceChildren(intakeScreen(view.intake, async (answers, missing) => {
    if (missing.length) {
      showMessage(`Please answer: ${missing.join("; ")}.`, "intake");
      return;
    }
    await act(() => api.intake(view.token, Boolean(view.intake.consent), answers), "intake");
  }));
  start.hidden = false;
}

// Runs `call`, the participant's `action` (a key of messages.js's FAILED): its answer, or null
// after saying why it failed. Success clears the last message. An action out of its phase
// (409) means the page is behind the server, e.g. the action's first attempt arrived before
// the connection dropped: the page reloads the session, and says so only if that was not it.
async function run(call, action) {
  busy(true);
  try {
    const answer = await call();
    clearError();
    return answer;
  } catch (e) {
    if (e.status === 409 && view && action !== "study") {
      const fresh = await api.load(view.token).catch(() => null);
      if (fresh) setView(fresh, false);
      if (fresh && e.retried) {
        clearError();
        return null;
      }
    }
    showError(action, e);
    return null;
  } finally {
    busy(false);
  }
}

async function openSession(token) {
  const next = await run(() => api.load(token), "load");
  if (next) {
    start.hidden = true;
    setView(next, true);
  }
}

async function showStart() {
  const sessions = (await run(() => api.sessions(), "list")) || [];
  if (amendState.locked) return;
  start.replaceChildren(
    startScreen(sessions, {
      explore: async () => {
        const next = await run(() => api.create("explore"), "explore");
        if (next) { start.hidden = true; setView(next, true); }
      },
      study: async (label) => {
        const next = await run(() => api.create("study", label), "study");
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
      // A move accepted: a refused one's message has done its work.
      if (amendState.errorAction === "drag") clearError();
      if (answer.waypoint !== selected || view.phase !== "correct") return;
      preview = { ...answer, clock };
      amendState.preview = { id: answer.preview, waypoint: answer.waypoint, q: answer.q, server_ms: answer.server_ms };
      hint.textContent = answer.orientation_kept ? "" : "The cup tilts here: the arm cannot keep it level at that spot.";
      refreshControls();
      schedule();
    })
    .catch((e) => {
      // A refused move leaves the cup where the last accepted one put it.
      showError("drag", e);
    })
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

// Whether the interpretation of the drag in progress waits for its release (the protocol's
// preview = "on-release"): the cup or a joint slider is held.
function previewHeld() {
  return view.preview === "on-release" && (pointer?.kind === "cup" || sliderHeld);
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

// The dot a click at canvas point (x, y) picks: the nearest interior one within PICK_PIXELS;
// on the cup's handle, not the selected one (a click there is on the cup).
function pickAt(x, y, onCup) {
  let best = null;
  view.plan.tips.forEach((tip, t) => {
    if (t === 0 || t === view.plan.tips.length - 1) return;
    const [sx, sy] = camera.project(tip);
    const d = Math.hypot(sx - x, sy - y);
    if (d < PICK_PIXELS && (!best || d < best.d)) best = { t, d };
  });
  return best && !(onCup && best.t === selected) ? best.t : null;
}

function overCup(x, y) {
  const [cx, cy] = camera.project(cupPosition());
  return Math.hypot(cx - x, cy - y) < HANDLE_PIXELS;
}

// The plane the cup moves in now: the toggle's, or the other while Shift is held.
function dragPlane() {
  return shiftHeld ? (planeSetting === "table" ? "vertical" : "table") : planeSetting;
}

// (Re)starts moving the cup from `origin` with the pointer where it is now, in the current
// plane. Along the table: where the pointer's ray meets the horizontal plane through the cup
// (or, seen edge-on, right and away by the pointer's motion); up and down: the point of the
// vertical line through the cup nearest the ray (or, seen from straight above, by the pointer's
// vertical motion). Called at the press and whenever the plane changes mid-drag, so the cup
// never jumps.
function anchorCup(p, origin) {
  const mode = dragPlane();
  const ray = camera.ray(p.x, p.y);
  Object.assign(p, { mode, origin, anchorX: p.x, anchorY: p.y, scale: camera.metresPerPixel(origin), map: "screen" });
  if (mode === "table") {
    const hit = Math.abs(ray.direction[2]) > 0.12 ? intersectPlane(ray, origin, [0, 0, 1]) : null;
    if (hit) Object.assign(p, { map: "plane", offset: vec3.sub(origin, hit) });
  } else {
    const s = closestOnVertical(ray, origin);
    if (s !== null) Object.assign(p, { map: "line", s0: s });
  }
  insetCamera = makeInset(mode);
}

// Where the cup goes with the pointer at (x, y); its height stays along the table, its place
// over the table stays up and down (exactly).
function cupTarget(p, x, y) {
  const [ox, oy, oz] = p.origin;
  const dx = x - p.anchorX, dy = y - p.anchorY;
  if (p.mode === "table") {
    if (p.map === "plane") {
      const hit = intersectPlane(camera.ray(x, y), p.origin, [0, 0, 1]);
      return hit ? [hit[0] + p.offset[0], hit[1] + p.offset[1], oz] : null;
    }
    const { right, away } = camera.axes();
    return [ox + (right[0] * dx - away[0] * dy) * p.scale, oy + (right[1] * dx - away[1] * dy) * p.scale, oz];
  }
  if (p.map === "line") {
    const s = closestOnVertical(camera.ray(x, y), p.origin);
    return s === null ? null : [ox, oy, oz + s - p.s0];
  }
  return [ox, oy, oz - dy * p.scale];
}

// The plane changed (the toggle, or Shift pressed or released): a drag goes on in the new one
// from where the cup is.
function planeChanged() {
  if (pointer?.kind === "cup") anchorCup(pointer, pointer.last || cupPosition());
  amendState.dragPlane = dragPlane();
  refreshToolbar();
  schedule();
}

function setShift(held) {
  if (held === shiftHeld) return;
  shiftHeld = held;
  planeChanged();
}

function setPlane(plane) {
  planeSetting = plane;
  planeChanged();
}

function setHover(t) {
  if (t === hovered) return;
  hovered = t;
  schedule();
}

canvas.addEventListener("pointerdown", (e) => {
  if (!view) return;
  const [x, y] = canvasPoint(e);
  setShift(e.shiftKey);
  const p = { x, y, startX: x, startY: y, id: e.pointerId, kind: "orbit", moved: false, last: null };
  if (e.button === 1 || e.button === 2) p.kind = "pan";
  else if (correcting() && e.button === 0 && overCup(x, y)) p.kind = "cup";
  // Shift-drag off the cup is a cup gesture that missed the cup: the camera stays put.
  else if (correcting() && e.shiftKey) p.kind = "none";
  pointer = p;
  if (p.kind === "cup") anchorCup(p, cupPosition());
  hovered = null;
  canvas.setPointerCapture(e.pointerId);
  schedule();
});

canvas.addEventListener("pointermove", (e) => {
  const [x, y] = canvasPoint(e);
  if (!pointer) {
    if (!correcting()) {
      canvas.style.cursor = "";
      return setHover(null);
    }
    const onCup = overCup(x, y);
    setHover(pickAt(x, y, onCup));
    canvas.style.cursor = onCup ? "move" : hovered !== null ? "pointer" : "";
    return;
  }
  if (e.pointerId !== pointer.id) return;
  const dx = x - pointer.x, dy = y - pointer.y;
  pointer.x = x;
  pointer.y = y;
  if (Math.hypot(x - pointer.startX, y - pointer.startY) >= CLICK_PIXELS) pointer.moved = true;
  if (pointer.kind === "cup") {
    setShift(e.shiftKey);
    const target = cupTarget(pointer, x, y);
    if (!target) return;
    pointer.last = target;
    amendState.dragTarget = target;
    sendDrag(dragRequest({ cup: target }), performance.now());
  } else if (pointer.kind === "pan") {
    camera.pan(dx, dy);
    schedule();
  } else if (pointer.kind === "orbit") {
    camera.orbit(dx, dy);
    schedule();
  } else if (pointer.moved && !pointer.told) {
    pointer.told = true;
    say("Shift-drag moves the cup: press on the cup, in its yellow halo. Right-drag moves the view.");
  }
});

canvas.addEventListener("pointerleave", () => {
  if (!pointer) setHover(null);
});

// A click (a press that never came CLICK_PIXELS or more from where it began, however it
// ended) picks the nearest waypoint dot, also when it landed on the cup's handle: a dot next to
// the selected one lies within the handle. Any other gesture is a drag and picks nothing,
// wherever it is released.
function endPointer(e) {
  if (!pointer || e.pointerId !== pointer.id) return;
  const [x, y] = canvasPoint(e);
  const click = !pointer.moved && Math.hypot(x - pointer.startX, y - pointer.startY) < CLICK_PIXELS;
  if (click && e.type === "pointerup" && pointer.kind !== "pan" && correcting()) {
    const t = pickAt(x, y, pointer.kind === "cup");
    if (t !== null) selectWaypoint(t);
  }
  pointer = null;
  insetCamera = null;
  schedule();
}
canvas.addEventListener("pointerup", endPointer);
// A slider let go anywhere ends its drag (its change event may not come if nothing moved).
window.addEventListener("pointerup", () => {
  if (sliderHeld) {
    sliderHeld = false;
    schedule();
  }
});
canvas.addEventListener("pointercancel", endPointer);
window.addEventListener("keydown", (e) => {
  if (e.key === "Shift") setShift(true);
});
window.addEventListener("keyup", (e) => {
  if (e.key === "Shift") setShift(false);
});
window.addEventListener("blur", () => setShift(false));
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
  const next = await run(() => api.correct(view.token, request), "correct");
  if (next) {
    ratings = {};
    setView(next, true);
    commitClock = { start: startClock, view };
  }
}

async function act(call, action) {
  const next = await run(call, action);
  if (next) setView(next, true);
}

// "It's right now": with no correction in the part, first asks whether the robot's motion
// really is right as it is.
async function stop() {
  if (view.iteration === 0 && !(await confirmed(ZERO_CORRECTIONS))) return;
  await act(() => api.stop(view.token), "stop");
}

// Shows `question` with Yes and No over the page; resolves with the answer.
function confirmed(question) {
  document.getElementById("confirm-text").textContent = question;
  confirmBox.hidden = false;
  amendState.confirming = question;
  document.getElementById("confirm-no").focus();
  return new Promise((resolve) => {
    const answer = (yes) => () => {
      confirmBox.hidden = true;
      amendState.confirming = null;
      document.getElementById("confirm-yes").onclick = null;
      document.getElementById("confirm-no").onclick = null;
      resolve(yes);
    };
    document.getElementById("confirm-yes").onclick = answer(true);
    document.getElementById("confirm-no").onclick = answer(false);
  });
}

// ---- the view's toolbar ---------------------------------------------------------------

// The toolbar over the view: the camera's presets (the pressed one is the view shown; none
// once orbited) and, while correcting, the drag plane in use.
function refreshToolbar() {
  toolbar.hidden = !view;
  if (!view) return;
  for (const kind of ["default", "top", "side"]) {
    document.getElementById(`view-${kind}`).setAttribute("aria-pressed", String(camera.preset === kind));
  }
  planeGroup.hidden = view.phase !== "correct";
  const plane = dragPlane();
  document.getElementById("plane-table").setAttribute("aria-pressed", String(plane === "table"));
  document.getElementById("plane-vertical").setAttribute("aria-pressed", String(plane === "vertical"));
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

// Where a participant is in the session, e.g. "Part 1 of 2 · correction 3 of 5": the
// correction being made, or, while rating it, the one just made.
function progressText(v) {
  const part = v.block.practice ? "Practice" : `Part ${v.block.part} of ${v.block.parts}`;
  if (v.phase === "done") return `All ${v.block.parts} parts done`;
  if (v.phase === "statements" && v.block.practice) return "Practice · done";
  if (v.phase === "goal") return `${part} · the goal`;
  if (v.phase === "statements") return `${part} · questions`;
  const correction = Math.min(v.iteration + (v.phase === "correct" ? 1 : 0), v.max_corrections);
  return `${part} · correction ${Math.max(1, correction)} of ${v.max_corrections}`;
}

function renderStatus() {
  const parts = [];
  progressLine.hidden = view.mode !== "study";
  if (view.mode === "study") {
    parts.push(`Participant ${view.participant}`);
    parts.push(view.block.practice ? "Practice round" : `Method ${view.block.label}`);
    progressLine.textContent = progressText(view);
    amendState.progress = progressLine.textContent;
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
        onpointerdown: () => { sliderHeld = true; },
        onchange: () => { sliderHeld = false; schedule(); },
        oninput: (e) => {
          const next = (preview ? preview.q : view.plan.waypoints[selected]).slice();
          next[j] = Number(e.target.value);
          sendDrag(dragRequest({ q: next }), performance.now());
        },
      }));
  });
  return el("div", {},
    el("label", { class: "row", for: "waypoint" }, el("span", { text: "Waypoint" }), slider, el("output", { id: "waypoint-output", text: `${selected} / ${n - 1}` })),
    el("p", { class: "note", text: "Click a dot on the blue path, or use the slider. Drag the cup to move it: along the table, or up and down (the buttons over the view choose; hold Shift for the other, also while dragging)." }),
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
    button(`answer-${k}`, null, () => act(() => api.answer(view.token, k), "answer")));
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
    parts.push(card(view.block.practice ? "Practice: the goal" : "The goal",
      el("p", { text: view.text.goal }),
      el("div", { class: "buttons" },
        button("replay", "Replay", () => { animation = { path: view.goal, start: performance.now() }; amendState.animating = true; schedule(); }),
        button("begin", "Start teaching", () => act(() => api.begin(view.token), "begin"), true))));
  } else if (phase === "correct") {
    const title = view.mode === "study" ? `Correction ${view.iteration + 1} of ${view.max_corrections}` : "Correct the robot";
    const body = [];
    if (view.text.instruction) body.push(el("p", { class: "instruction", text: view.text.instruction }));
    body.push(waypointControls());
    if (view.norms) body.push(normChooser());
    body.push(el("div", { class: "buttons" },
      button("correct", "Correct", commit, true, !preview || Boolean(animation)),
      view.mode === "study" ? button("stop", "It's right now", stop) : null,
      view.goal ? button("show-goal", showGoal ? "Hide goal" : "Show goal", () => { showGoal = !showGoal; renderPanel(); schedule(); }) : null));
    parts.push(card(title, ...body));
  } else if (phase === "rate") {
    const [first, second] = view.text.ratings;
    const anchors = [view.text.disagree, view.text.agree];
    const submit = button("submit-ratings", "Submit", () =>
      act(() => api.ratings(view.token, ratings.corrected, ratings.planned), "ratings"), true, !(ratings.corrected && ratings.planned));
    const change = (key) => (v) => { ratings[key] = v; submit.disabled = !(ratings.corrected && ratings.planned); };
    parts.push(card("Rate this correction",
      el("p", { class: "note", text: "Orange: the corrected trajectory. Blue: the robot's new plan." }),
      likert("rating-corrected", first, view.scale, anchors, change("corrected")),
      likert("rating-planned", second, view.scale, anchors, change("planned")),
      el("div", { class: "buttons sticky" }, submit)));
  } else if (phase === "ask") {
    parts.push(queryCard());
  } else if (phase === "statements" && view.block.practice) {
    parts.push(card("The practice is over",
      el("p", { text: view.text.practice_done }),
      el("div", { class: "buttons" },
        button("end-practice", "Start the study", () => act(() => api.statements(view.token, []), "statements"), true))));
  } else if (phase === "statements") {
    statements = new Array(view.text.statements.length).fill(0);
    const anchors = [view.text.disagree, view.text.agree];
    const submit = button("submit-statements", "Continue", () =>
      act(() => api.statements(view.token, statements), "statements"), true, statements.length > 0);
    const items = view.text.statements.map((s, k) =>
      likert(`statement-${k + 1}`, s, view.scale, anchors, (v) => { statements[k] = v; submit.disabled = statements.some((a) => !a); }));
    parts.push(card(`Method ${view.block.label}: your impressions`, ...items, el("div", { class: "buttons sticky" }, submit)));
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
  onConnection(connectionChanged);
  document.getElementById("message-close").addEventListener("click", clearError);
  for (const kind of ["default", "top", "side"]) document.getElementById(`view-${kind}`).addEventListener("click", () => setPreset(kind));
  document.getElementById("plane-table").addEventListener("click", () => setPlane("table"));
  document.getElementById("plane-vertical").addEventListener("click", () => setPlane("vertical"));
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
