// The studio end to end in a real browser (Debian's Chromium, driven by playwright-core).
//
// Starts `amend studio` on a free port with a fresh database, then as a person would: explores
// (picks a waypoint by clicking its dot, drags the cup with the mouse, switches the norm,
// commits corrections; then under the adaptive interpretation, a correction followed by its
// query "which one did you mean?", answered), places the cup on study-conflict (a second
// studio: a drag that comes back to its press point stays a drag, the cup's label and the dot
// a click would pick, the translucent arm, shadows, the inset while dragging, the drag-plane
// toggle and Shift mid-drag, Shift-drag off the cup, the top and side views), runs a study
// session (goal, a correction, the two ratings), kills the server with SIGKILL, starts it again on the same database and checks
// that the page resumes the session where it was. Along the way, a participant's whole session
// (issue 16, item 2): a start-screen message shown over the screen and cleared when the retry
// succeeds; the progress line on one line; the question before "It's right now" with no
// correction (No, then in the second part Yes); a cup dragged out of reach, its plain message
// and the message cleared when the cup comes back; the server killed mid-drag, the connection
// banner, the server back on the same port, the banner gone and the drag through. Last, a studio that asks for an access code
// (--token, as beyond loopback): the page refused without the printed link, let in with it
// (the cookie carries the code to the page's files and calls), and the page's message when the
// code is lost. It writes what the page drew and measured to the JSON file
// AMEND_E2E_OUT; the Rust test that runs this script (crates/amend/tests/studio_browser.rs)
// checks that against the database and `amend extrapolate`.
//
// Environment:
//   AMEND_BIN          the amend binary (required)
//   AMEND_E2E_DIR      a scratch folder: the database and the browser profile go here (required)
//   AMEND_E2E_OUT      where to write the results (required)
//   AMEND_SCREENSHOTS  a folder for the page's screenshots (optional)
//   CHROMIUM           the browser (default /usr/bin/chromium)

import { spawn } from "node:child_process";
import { mkdirSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";

const BIN = required("AMEND_BIN");
const DIR = required("AMEND_E2E_DIR");
const OUT = required("AMEND_E2E_OUT");
const SHOTS = process.env.AMEND_SCREENSHOTS || null;
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const DB = join(DIR, "studio.sqlite");
// The paper's protocol with a practice round of one correction before the parts.
const PROTOCOL = join(DIR, "protocol.toml");
const STUDY = ["--protocol", PROTOCOL];
const DRAG_MOVES = 30;
const TIMEOUT = 60_000;

function required(name) {
  const value = process.env[name];
  if (!value) {
    console.error(`studio e2e: set ${name}`);
    process.exit(2);
  }
  return value;
}

function log(...parts) {
  console.log("studio e2e:", ...parts);
}

function check(condition, message) {
  if (!condition) throw new Error(`check failed: ${message}`);
}

// Starts the server; resolves with the process, its URL and the printed link (the URL with
// ?token=... when the server asks for an access code) once it has printed them. `token` is
// given through AMEND_STUDIO_TOKEN; without it the variable is unset, whatever the caller's
// environment says.
function startServer(db = DB, token = null, extra = [], port = 0) {
  return new Promise((resolve, reject) => {
    const env = { ...process.env };
    delete env.AMEND_STUDIO_TOKEN;
    if (token) env.AMEND_STUDIO_TOKEN = token;
    const child = spawn(BIN, ["studio", "--port", String(port), "--db", db, ...extra], { stdio: ["ignore", "pipe", "pipe"], env });
    let out = "";
    let err = "";
    const timer = setTimeout(() => reject(new Error(`the server printed no URL in ${TIMEOUT} ms:\n${out}\n${err}`)), TIMEOUT);
    child.stdout.on("data", (chunk) => {
      out += chunk;
      const match = out.match(/amend studio: (http:\/\/127\.0\.0\.1:\d+\/)(\?token=\S+)?\n/);
      if (match) {
        clearTimeout(timer);
        resolve({ child, url: match[1], link: match[1] + (match[2] || "") });
      }
    });
    child.stderr.on("data", (chunk) => (err += chunk));
    child.on("exit", (code, signal) => {
      clearTimeout(timer);
      if (!out.includes("amend studio:")) reject(new Error(`the server exited (${code ?? signal}):\n${err}`));
    });
  });
}

function kill(server) {
  return new Promise((resolve) => {
    if (server.child.exitCode !== null || server.child.signalCode !== null) return resolve();
    server.child.once("exit", () => resolve());
    server.child.kill("SIGKILL");
  });
}

const consoleErrors = [];
const state = (page) => page.evaluate(() => JSON.parse(JSON.stringify(window.amendState)));

async function waitFor(page, predicate, arg, what) {
  try {
    await page.waitForFunction(predicate, arg, { timeout: TIMEOUT, polling: 10 });
  } catch (e) {
    const s = await state(page).catch(() => null);
    if (SHOTS) await page.screenshot({ path: join(SHOTS, "failure.png") }).catch(() => {});
    const brief = s && { phase: s.phase, error: s.error, busy: s.busy, animating: s.animating, selected: s.selected, preview: s.preview, drags: s.latencies.drag.length, cup: s.drawn && s.drawn.cupScreen };
    throw new Error(`timed out waiting for ${what}; page state: ${JSON.stringify(brief)}; console errors: ${consoleErrors.join("; ") || "none"}`);
  }
}

// Waits until the page is idle in `phase`: no request in flight, no animation running.
const idle = (page, phase) =>
  waitFor(page, (p) => window.amendState.ready && window.amendState.phase === p && !window.amendState.busy && !window.amendState.animating, phase, `phase ${phase}`);

async function shot(page, name) {
  if (!SHOTS) return;
  mkdirSync(SHOTS, { recursive: true });
  await page.screenshot({ path: join(SHOTS, name) });
  log(`screenshot ${name}`);
}

// Clicks waypoint t's dot on the plan; checks the page selected it.
async function pickWaypoint(page, t) {
  const s = await state(page);
  const [x, y] = s.drawn.waypointScreens[t];
  await page.mouse.click(x, y);
  // Selected, and drawn so: the cup's screen position a drag starts from is then the new one.
  await waitFor(page, (t) => window.amendState.selected === t && window.amendState.drawn.selected === t, t, `waypoint ${t} selected`);
}

// Presses on the cup, moves it twice by `step` pixels and releases, waiting for nothing (for a
// drag whose answers are not to come: a server down, an access code lost).
async function nudgeCup(page, step) {
  const [x, y] = (await state(page)).drawn.cupScreen;
  await page.mouse.move(x, y);
  await page.mouse.down();
  await page.mouse.move(x + step[0], y + step[1]);
  await page.mouse.move(x + 2 * step[0], y + 2 * step[1]);
  await page.mouse.up();
}

// Presses on the cup and moves the mouse `moves` times, each time waiting until the page has
// drawn the extrapolation of that move. Returns the drag latencies the page measured.
async function dragCup(page, moves, step) {
  const before = (await state(page)).latencies.drag.length;
  const s = await state(page);
  let [x, y] = s.drawn.cupScreen;
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let k = 1; k <= moves; k++) {
    x += step[0];
    y += step[1];
    await page.mouse.move(x, y);
    await waitFor(page, (n) => window.amendState.latencies.drag.length >= n && !window.amendState.busy, before + k, `drag move ${k} drawn`);
  }
  await page.mouse.up();
  const after = await state(page);
  check(!after.error, `the page showed an error while dragging: ${after.error}`);
  return { page: after.latencies.drag.slice(before), server: after.latencies.dragServer.slice(before) };
}

// What the page shows of the current preview, for the Rust side to check.
async function drawnPreview(page) {
  const s = await state(page);
  check(s.preview && s.drawn.preview === s.preview.id, "the drawn extrapolation is the latest preview");
  check(s.drawn.correctedWaypoints && s.drawn.correctedWaypoints.length === s.plan.length, "an extrapolated trajectory is drawn");
  return {
    id: s.preview.id,
    waypoint: s.preview.waypoint,
    q: s.preview.q,
    drawn: s.drawn.correctedWaypoints,
    drawnTips: s.drawn.corrected,
    plan: s.plan,
  };
}

// Moves the mouse from where it is to (x, y) in `moves` steps, each time waiting until the
// page has drawn that move's extrapolation (the button is held by the caller).
async function moveDrawn(page, from, to, moves) {
  const before = (await state(page)).latencies.drag.length;
  for (let k = 1; k <= moves; k++) {
    const x = from[0] + ((to[0] - from[0]) * k) / moves;
    const y = from[1] + ((to[1] - from[1]) * k) / moves;
    await page.mouse.move(x, y);
    await waitFor(page, (n) => window.amendState.latencies.drag.length >= n && !window.amendState.busy, before + k, `drag move ${k} drawn`);
  }
}

// The inset's pixels that are not its background: how much of it is drawn.
const insetCoverage = (page) =>
  page.evaluate(() => {
    const canvas = document.getElementById("scene");
    const gl = canvas.getContext("webgl");
    const box = canvas.getBoundingClientRect();
    const ratio = canvas.width / canvas.clientWidth;
    const [left, top, width, height] = window.amendState.drawn.inset.rect;
    const w = Math.floor((width - 4) * ratio), h = Math.floor((height - 4) * ratio);
    const x = Math.round((left - box.left + 2) * ratio);
    const y = canvas.height - Math.round((top - box.top + 2) * ratio) - h;
    const pixels = new Uint8Array(w * h * 4);
    gl.readPixels(x, y, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    let drawn = 0;
    for (let k = 0; k < pixels.length; k += 4) {
      if (Math.abs(pixels[k] - 246) + Math.abs(pixels[k + 1] - 248) + Math.abs(pixels[k + 2] - 250) > 12) drawn += 1;
    }
    return drawn / (w * h);
  });

// Whether the element `selector` is what a person sees at its centre: nothing covers it.
const onTop = (page, selector) =>
  page.$eval(selector, (node) => {
    const r = node.getBoundingClientRect();
    const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
    return r.width > 0 && hit !== null && node.contains(hit);
  });

// How many lines the text of `selector` takes.
const lines = (page, selector) =>
  page.$eval(selector, (node) => {
    const range = document.createRange();
    range.selectNodeContents(node);
    return new Set([...range.getClientRects()].map((r) => Math.round(r.top))).size;
  });

// The progress line the page should show: "Part 1 of 2 · correction 3 of 5".
const progress = (s, rest) => `Part ${s.block.part} of ${s.block.parts} · ${rest}`;

// The sizes every control must fit in (issue 16, item 5), and the one the test runs at.
const LAYOUTS = [{ width: 1280, height: 720 }, { width: 1920, height: 1080 }];
const RUN_SIZE = { width: 1280, height: 800 };

// At each of LAYOUTS: every button shown (the page's and the panel's, the screens' and the
// dialogs') lies within the window, none wraps the progress line, and the toast and hint
// cover neither the legend nor the help line. Back at RUN_SIZE after. `where` names the screen.
async function layoutFits(page, where) {
  const sizes = [];
  for (const size of LAYOUTS) {
    await page.setViewportSize(size);
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    const found = await page.evaluate(() => {
      const shown = (e) => e.offsetParent !== null || getComputedStyle(e).position === "fixed";
      const outside = [];
      let count = 0;
      for (const b of document.querySelectorAll("button")) {
        if (!shown(b) || b.closest("[hidden]")) continue;
        count += 1;
        const r = b.getBoundingClientRect();
        if (r.left < 0 || r.top < 0 || r.right > window.innerWidth || r.bottom > window.innerHeight) outside.push(`${b.id || b.textContent} at [${r.left}, ${r.top}, ${r.right}, ${r.bottom}]`);
      }
      const overlap = (a, b) => {
        const x = a.getBoundingClientRect(), y = b.getBoundingClientRect();
        return x.width > 0 && y.width > 0 && x.left < y.right && y.left < x.right && x.top < y.bottom && y.top < x.bottom;
      };
      const covered = [];
      for (const [over, under] of [["toast", "legend"], ["hint", "help"], ["toast", "help"], ["hint", "legend"]]) {
        const a = document.getElementById(over), b = document.getElementById(under);
        if (!a.hidden && a.textContent && !b.hidden && overlap(a, b)) covered.push(`${over} over ${under}`);
      }
      const progress = document.getElementById("progress");
      const range = document.createRange();
      range.selectNodeContents(progress);
      const progressLines = new Set([...range.getClientRects()].map((r) => Math.round(r.top))).size;
      return { count, outside, covered, progressLines: progress.hidden ? 0 : progressLines };
    });
    check(found.outside.length === 0, `${where} at ${size.width} x ${size.height}: buttons outside the window: ${found.outside.join("; ")}`);
    check(found.covered.length === 0, `${where} at ${size.width} x ${size.height}: ${found.covered.join("; ")}`);
    check(found.progressLines <= 1, `${where} at ${size.width} x ${size.height}: the progress wraps`);
    sizes.push(found.count);
  }
  await page.setViewportSize(RUN_SIZE);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  check(sizes.every((n) => n > 0), `${where}: buttons were checked (${sizes})`);
  log(`layout: ${where} fits at 1280 x 720 and 1920 x 1080 (${sizes[0]} buttons)`);
}

const messageShown = (page) => page.$eval("#message", (m) => !m.hidden);

const pressed = (page, id) => page.$eval(id, (b) => b.getAttribute("aria-pressed") === "true");
const distance = (a, b) => Math.hypot(...a.map((v, k) => v - b[k]));

// Placing the cup precisely, on study-conflict (issue 16, item 1): the click-or-drag decision
// on the whole gesture; the cup labelled with its waypoint and the dot a click would pick
// ringed; the arm translucent while correcting; shadows and drop lines; the inset while
// dragging; the drag-plane toggle and Shift, also mid-drag; Shift-drag off the cup leaving the
// camera alone; the top and side views.
async function placing(browser) {
  const server = await startServer(join(DIR, "conflict.sqlite"), null, ["--scene", "study-conflict"]);
  const page = await browser.newPage();
  page.on("console", (m) => m.type() === "error" && consoleErrors.push(m.text()));
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  const out = {};
  try {
    await page.goto(server.url);
    await waitFor(page, () => window.amendState.ready, undefined, "the start screen");
    await page.click("#explore");
    await idle(page, "correct");
    check(await page.isVisible("#toolbar") && await page.isVisible("#plane-group"), "the view and drag-plane buttons are shown");
    check(await pressed(page, "#view-default") && await pressed(page, "#plane-table"), "the default view, along the table");

    // Issue 16: pick waypoint 6, drag the cup over the screen position of dot 8, release; then
    // press on the cup, 10 px down, back to 2 px from the press, release. Both are drags: the
    // selection and the preview stay.
    await pickWaypoint(page, 6);
    let s = await state(page);
    check(!s.drawn.armTranslucent, "the arm is opaque before a correction");
    check(s.drawn.label && s.drawn.label.startsWith("Waypoint 6,"), `the cup is labelled with its waypoint: ${s.drawn.label}`);
    check(await page.isHidden("#inset"), "no inset before a drag");
    const dot8 = s.drawn.waypointScreens[8];
    await page.mouse.move(...s.drawn.cupScreen);
    await page.mouse.down();
    await moveDrawn(page, s.drawn.cupScreen, dot8, 12);
    // While dragging: the inset, from above; the arm translucent.
    s = await state(page);
    check(s.drawn.inset && s.drawn.inset.view === "top" && (await page.isVisible("#inset")), `the top view inset while dragging along the table: ${JSON.stringify(s.drawn.inset)}`);
    check((await page.textContent("#inset-caption")) === "Top view", "the inset says what it shows");
    const [il, it, iw, ih] = s.drawn.inset.rect;
    const [icx, icy] = s.drawn.inset.cup;
    check(icx > il && icx < il + iw && icy > it && icy < it + ih, `the cup is in the inset: ${s.drawn.inset.cup} in ${s.drawn.inset.rect}`);
    const coverage = await insetCoverage(page);
    check(coverage > 0.05, `the inset is drawn: ${(coverage * 100).toFixed(1)}% of it`);
    check(s.drawn.armTranslucent, "the arm is translucent while the cup is dragged");
    await shot(page, "studio-drag.png");
    await page.mouse.up();
    await idle(page, "correct");
    s = await state(page);
    check(s.drawn.inset === null && (await page.isHidden("#inset")), "the inset goes with the drag");
    check(s.selected === 6 && s.preview && s.preview.waypoint === 6, `a drag over dot 8 keeps waypoint 6: selected ${s.selected}`);
    check(s.drawn.armTranslucent, "the arm stays translucent while the correction is in progress");
    const press = s.drawn.cupScreen;
    check(distance(press, dot8) < 8, `the cup is over dot 8 on screen: ${press} vs ${dot8}`);
    await page.mouse.move(...press);
    await page.mouse.down();
    await moveDrawn(page, press, [press[0], press[1] + 10], 2);
    await moveDrawn(page, [press[0], press[1] + 10], [press[0], press[1] + 2], 2);
    await page.mouse.up();
    await idle(page, "correct");
    s = await state(page);
    check(s.selected === 6, `a drag that came back to 2 px of its press is a drag: the selection stays (${s.selected})`);
    check(s.preview && s.preview.waypoint === 6 && s.drawn.preview === s.preview.id, "the preview stays, drawn");
    check(!(await page.$eval("#correct", (b) => b.disabled)), "Correct stays enabled");
    log("a drag back to its press point is a drag: selection and preview kept");

    // Shadows and drop lines: of both paths and of the cup, on the surface under it.
    check(s.drawn.shadows.includes("plan") && s.drawn.shadows.includes("corrected"), `both paths cast shadows: ${s.drawn.shadows}`);
    const surfaces = { table: 0, laptop: 0.0254 };
    check(s.drawn.surface in surfaces && Math.abs(s.drawn.cupFoot[2] - surfaces[s.drawn.surface]) < 1e-9, `the cup's shadow lies on the ${s.drawn.surface}: ${s.drawn.cupFoot}`);
    check(s.drawn.cupFoot[0] === s.drawn.cup[0] && s.drawn.cupFoot[1] === s.drawn.cup[1] && s.drawn.cup[2] > s.drawn.cupFoot[2], "straight below the cup");
    check(/^Waypoint 6, 0\.\d\d m above the (table|laptop)$/.test(s.drawn.label), `the label: ${s.drawn.label}`);
    // The cup now hides dot 8 on screen: hovering it rings dot 8, the one a click would pick.
    await page.mouse.move(press[0] + 1, press[1]);
    await waitFor(page, () => window.amendState.drawn.hovered === 8, undefined, "dot 8 ringed under the cup");
    await page.mouse.move(5, 5);
    await waitFor(page, () => window.amendState.drawn.hovered === null, undefined, "no ring off the dots");

    // The drag-plane toggle: the same mouse motion moves the cup along the table, or up.
    const dragBy = async (dy) => {
      const before = await state(page);
      await page.mouse.move(...before.drawn.cupScreen);
      await page.mouse.down();
      await moveDrawn(page, before.drawn.cupScreen, [before.drawn.cupScreen[0], before.drawn.cupScreen[1] + dy], 4);
      const during = await state(page);
      await page.mouse.up();
      await idle(page, "correct");
      return { from: before.drawn.cup, target: during.dragTarget, preview: during.preview.id, inset: during.drawn.inset, to: (await state(page)).drawn.cup };
    };
    const along = await dragBy(-24);
    check(along.target[2] === along.from[2], `along the table the cup keeps its height: ${along.from} -> ${along.target}`);
    check(distance(along.target.slice(0, 2), along.from.slice(0, 2)) > 0.02, "and moves over the table");
    await page.click("#plane-vertical");
    check(await pressed(page, "#plane-vertical") && !(await pressed(page, "#plane-table")), "the toggle shows up/down");
    const vertical = await dragBy(-24);
    check(vertical.target[0] === vertical.from[0] && vertical.target[1] === vertical.from[1], `up/down the cup keeps its place over the table: ${vertical.from} -> ${vertical.target}`);
    check(vertical.target[2] - vertical.from[2] > 0.02, `and rises: ${vertical.from[2]} -> ${vertical.target[2]}`);
    check(vertical.to[2] - vertical.from[2] > 0.02 && distance(vertical.to.slice(0, 2), vertical.from.slice(0, 2)) < 0.005, `the arm follows: ${vertical.from} -> ${vertical.to}`);
    check(vertical.inset && vertical.inset.view === "side", "up/down, the inset is the side view");
    out.toggle = { along, vertical };
    await page.click("#plane-table");

    // Shift switches the plane while held, mid-drag, without a jump.
    s = await state(page);
    let at = s.drawn.cupScreen;
    await page.mouse.move(...at);
    await page.mouse.down();
    await moveDrawn(page, at, [at[0] - 12, at[1]], 3);
    at = [at[0] - 12, at[1]];
    const flat = (await state(page)).dragTarget;
    await page.keyboard.down("Shift");
    await waitFor(page, () => window.amendState.dragPlane === "vertical" && window.amendState.drawn.inset && window.amendState.drawn.inset.view === "side", undefined, "Shift: up/down mid-drag");
    check(await pressed(page, "#plane-vertical"), "the toggle shows Shift's plane");
    await moveDrawn(page, at, [at[0], at[1] - 15], 3);
    at = [at[0], at[1] - 15];
    const raised = (await state(page)).dragTarget;
    check(raised[0] === flat[0] && raised[1] === flat[1] && raised[2] > flat[2] + 0.01, `with Shift the cup rises from where it was: ${flat} -> ${raised}`);
    await page.keyboard.up("Shift");
    await waitFor(page, () => window.amendState.dragPlane === "table" && window.amendState.drawn.inset.view === "top", undefined, "Shift released: along the table");
    await moveDrawn(page, at, [at[0] + 12, at[1]], 3);
    const moved = (await state(page)).dragTarget;
    check(moved[2] === raised[2] && distance(moved, raised) > 0.01, `released, along the table at the new height: ${raised} -> ${moved}`);
    await page.mouse.up();
    await idle(page, "correct");
    log("drag plane: the toggle and Shift (mid-drag) move the cup along the table or up and down");

    // The presets: from above the cup stands on its shadow; from the side, straight above it.
    await page.click("#view-top");
    await waitFor(page, () => window.amendState.camera.preset === "top", undefined, "the top view");
    s = await state(page);
    check(Math.abs(s.camera.pitch - Math.PI / 2) < 1e-9 && s.camera.ortho, `the top view looks straight down: ${JSON.stringify(s.camera)}`);
    check(distance(s.drawn.cupScreen, s.drawn.cupFootScreen) < 0.5, `from above the cup covers its shadow: ${s.drawn.cupScreen} vs ${s.drawn.cupFootScreen}`);
    check(await pressed(page, "#view-top"), "the top button is pressed");
    await shot(page, "studio-top.png");
    const top = s.drawn.waypointScreens;
    await page.click("#view-side");
    await waitFor(page, () => window.amendState.camera.preset === "side", undefined, "the side view");
    s = await state(page);
    check(Math.abs(s.camera.pitch) < 1e-9 && s.camera.ortho, `the side view looks level: ${JSON.stringify(s.camera)}`);
    check(Math.abs(s.drawn.cupScreen[0] - s.drawn.cupFootScreen[0]) < 0.5 && s.drawn.cupFootScreen[1] > s.drawn.cupScreen[1] + 20, "from the side the shadow is straight below the cup");
    check(distance(s.drawn.waypointScreens[1], top[1]) > 5, "the views differ");
    await page.click("#view-default");
    await waitFor(page, () => window.amendState.camera.preset === "default", undefined, "the default view");
    s = await state(page);
    check(s.camera.yaw === -2.2 && s.camera.pitch === 0.55 && !s.camera.ortho, `the default view is back: ${JSON.stringify(s.camera)}`);
    log("views: top, side and default presets; the inset while dragging");

    // Shift-drag off the cup leaves the camera where it is (a cup gesture that missed); a
    // right-drag pans.
    s = await state(page);
    const still = JSON.stringify(s.camera);
    await page.keyboard.down("Shift");
    await page.mouse.move(40, 420);
    await page.mouse.down();
    for (let k = 1; k <= 5; k++) await page.mouse.move(40 + 10 * k, 420 - 6 * k);
    await page.mouse.up();
    await page.keyboard.up("Shift");
    await idle(page, "correct");
    await waitFor(page, () => !document.getElementById("toast").hidden, undefined, "the note on a Shift-drag off the cup");
    const note = await page.textContent("#toast");
    check(note.includes("press on the cup"), `a Shift-drag off the cup says how to move it: ${note}`);
    s = await state(page);
    check(JSON.stringify(s.camera) === still, `Shift-drag off the cup does not move the camera: ${still} -> ${JSON.stringify(s.camera)}`);
    check(s.selected === 6 && s.preview, "nor the correction");
    await page.mouse.move(40, 420);
    await page.mouse.down({ button: "right" });
    for (let k = 1; k <= 5; k++) await page.mouse.move(40 + 10 * k, 420);
    await page.mouse.up({ button: "right" });
    await idle(page, "correct");
    s = await state(page);
    check(JSON.stringify(s.camera.target) !== JSON.stringify(JSON.parse(still).target), "a right-drag pans");

    // Another waypoint: the correction given up, the arm opaque again.
    await pickWaypoint(page, 12);
    s = await state(page);
    check(!s.drawn.armTranslucent && !s.preview, "picking another waypoint ends the correction");
    check(consoleErrors.length === 0, `no errors in the page's console: ${consoleErrors.join("; ")}`);
    await page.close();
    out.db = join(DIR, "conflict.sqlite");
    out.token = s.token;
    return out;
  } finally {
    await kill(server);
  }
}

// The protocol's preview = "on-release" (issue 16, item 5): while the cup is held the arm
// follows it but no interpretation is drawn; released, it is. A third studio, with no consent
// or questions to answer first.
async function previewOnRelease(browser) {
  const db = join(DIR, "release.sqlite");
  const protocol = join(DIR, "release.toml");
  writeFileSync(protocol, 'preview = "on-release"\ndemographics = []\n[consent]\ntext = ""\n');
  const server = await startServer(db, null, ["--protocol", protocol]);
  const page = await browser.newPage();
  page.on("console", (m) => m.type() === "error" && consoleErrors.push(m.text()));
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  try {
    const created = await fetch(`${server.url}api/sessions`, {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ mode: "study", participant: "R1" }),
    }).then((r) => r.json());
    await page.goto(`${server.url}?session=${created.token}`);
    await idle(page, "goal");
    await page.click("#begin");
    await idle(page, "correct");
    let s = await state(page);
    let [x, y] = s.drawn.cupScreen;
    await page.mouse.move(x, y);
    await page.mouse.down();
    for (let k = 1; k <= 6; k++) {
      await page.mouse.move(x + 3 * k, y + 4 * k);
      await waitFor(page, (n) => window.amendState.latencies.drag.length >= n && !window.amendState.busy, k, `held move ${k} drawn`);
    }
    const held = await state(page);
    check(held.preview && held.drawn.previewHeld && held.drawn.corrected === null, "while the cup is held, no interpretation is drawn");
    check(JSON.stringify(held.drawn.cup) !== JSON.stringify(s.drawn.cup), "the arm follows the held cup");
    await shot(page, "studio-preview-held.png");
    await page.mouse.up();
    await waitFor(page, () => window.amendState.drawn && !window.amendState.drawn.previewHeld && window.amendState.drawn.corrected !== null, undefined, "the interpretation drawn on release");
    s = await state(page);
    check(s.drawn.preview === held.preview.id, "the interpretation drawn is the last held move's");
    await waitFor(page, (n) => window.amendState.latencies.dragPresented.length >= n, 6, "the held moves' frames presented");
    s = await state(page);
    check(s.latencies.dragPresented.every((p, k) => p >= s.latencies.drag[k]), "a frame is presented after it is drawn");
    await page.close();
    log("preview on release: none drawn while the cup is held, drawn once released");
    return { db, token: created.token, preview: held.preview.id };
  } finally {
    await kill(server);
  }
}

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

// The practice round, from its goal to its end (issue 16, item 2): its own scene (no laptop),
// progress and labels, one correction rated, then "The practice is over" and the first part.
async function practiceRound(page) {
  const goal = await state(page);
  check(goal.block.practice && goal.block.part === 0 && goal.block.parts === 2, `the practice comes first: ${JSON.stringify(goal.block)}`);
  check(goal.progress === "Practice · the goal", `the practice's progress: ${goal.progress}`);
  check((await page.textContent("#status")).includes("Practice round"), "the status line names the practice");
  check(JSON.stringify(goal.legend) === JSON.stringify(["goal"]), `the practice scene has no laptop: ${goal.legend}`);
  check((await page.textContent("#panel")).includes("Practice round: teach the robot"), "the practice's task is shown");
  await shot(page, "studio-practice-goal.png");
  await layoutFits(page, "the practice's goal");
  await page.click("#begin");
  await idle(page, "correct");
  check((await state(page)).progress === "Practice · correction 1 of 1", `the practice's progress: ${(await state(page)).progress}`);
  await dragCup(page, 8, [2, 3]);
  const drawn = await drawnPreview(page);
  await page.click("#correct");
  await idle(page, "rate");
  await page.check("#rating-corrected-4");
  await page.check("#rating-planned-4");
  await page.click("#submit-ratings");
  await idle(page, "statements");
  const over = await state(page);
  check(over.progress === "Practice · done", `the practice's end: ${over.progress}`);
  check(await page.isVisible("#end-practice") && !(await page.$("fieldset.likert")), "the practice ends without statements");
  check((await page.textContent("#panel")).includes("The practice is over"), "the page says the practice is over");
  await shot(page, "studio-practice-done.png");
  await layoutFits(page, "the practice's end");
  await page.click("#end-practice");
  await idle(page, "goal");
  const first = await state(page);
  check(!first.block.practice && first.block.part === 1 && first.block.position === 1, `the first part after the practice: ${JSON.stringify(first.block)}`);
  log("practice: its goal, one correction rated, its end, then part 1");
  return { token: goal.token, preview: drawn.id };
}

async function main() {
  mkdirSync(DIR, { recursive: true });
  writeFileSync(PROTOCOL, '[practice]\nscene = "practice"\nmax_corrections = 1\n');
  let server = await startServer(DB, null, STUDY);
  log(`server at ${server.url}`);
  const browser = await chromium.launchPersistentContext(join(DIR, "profile"), {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--enable-unsafe-swiftshader",
    ],
  });
  const result = {};
  try {
    const page = await browser.newPage();
    page.on("console", (m) => m.type() === "error" && consoleErrors.push(m.text()));
    page.on("pageerror", (e) => consoleErrors.push(String(e)));

    // ---- explore ----------------------------------------------------------------------
    await page.goto(server.url);
    await waitFor(page, () => window.amendState.ready, undefined, "the start screen");
    await page.click("#explore");
    await idle(page, "correct");
    const webgl = await page.evaluate(() => {
      const gl = document.getElementById("scene").getContext("webgl");
      const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
      return info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl ? "webgl" : null;
    });
    log(`renderer: ${webgl}`);
    const s0 = await state(page);
    const n = s0.plan.length;
    const target = s0.selected === 4 ? 5 : 4;
    check(target >= 1 && target <= n - 2, `waypoint ${target} is interior (n = ${n})`);
    await pickWaypoint(page, target);
    const norms = await page.$$eval('input[name="norm"]', (xs) => xs.map((x) => x.value));
    check(norms.length >= 2, `the norm chooser offers several norms: ${norms}`);
    const firstNorm = await page.$eval('input[name="norm"]:checked', (x) => x.value);
    const drag = await dragCup(page, DRAG_MOVES, [-2, 1]);
    const first = { ...(await drawnPreview(page)), norm: firstNorm };
    check(first.waypoint === target, "the preview is of the picked waypoint");
    // The same correction under another norm.
    const otherNorm = norms.find((x) => x !== firstNorm);
    await page.check(`input[name="norm"][value="${otherNorm}"]`);
    await waitFor(page, (id) => window.amendState.drawn.preview !== null && window.amendState.drawn.preview > id && !window.amendState.busy, first.id, "the other norm's extrapolation drawn");
    const second = { ...(await drawnPreview(page)), norm: otherNorm };
    check(JSON.stringify(second.q) === JSON.stringify(first.q), "switching the norm keeps the correction");
    await shot(page, "studio-explore.png");
    // Commit: weights update, replan, the new plan drawn.
    const commits = [];
    const beforeWeights = await page.$$eval("#weights .weight-value", (xs) => xs.map((x) => x.textContent));
    await page.click("#correct");
    await waitFor(page, (k) => window.amendState.latencies.commit.length > k, 0, "the new plan drawn");
    await idle(page, "correct");
    const afterCommit = await state(page);
    commits.push(...afterCommit.latencies.commit.map((ms, k) => ({ ms, plan_ms: afterCommit.latencies.commitPlan[k] })));
    check(afterCommit.iteration === 1, "one correction counted");
    check(JSON.stringify(afterCommit.plan) !== JSON.stringify(first.plan), "the robot replanned");
    const afterWeights = await page.$$eval("#weights .weight-value", (xs) => xs.map((x) => x.textContent));
    check(afterWeights.length > 0 && JSON.stringify(afterWeights) !== JSON.stringify(beforeWeights), `the weight bars changed: ${beforeWeights} -> ${afterWeights}`);
    // More commits, for the latency: pick, drag a little, correct.
    for (let k = 0; k < 4; k++) {
      await pickWaypoint(page, 2 + k);
      await dragCup(page, 3, [0, -3]);
      const count = (await state(page)).latencies.commit.length;
      await page.click("#correct");
      await waitFor(page, (c) => window.amendState.latencies.commit.length > c, count, "the new plan drawn");
      await idle(page, "correct");
    }
    const explored = await state(page);
    result.latency = {
      drag_ms: drag.page,
      drag_server_ms: drag.server,
      commit_ms: explored.latencies.commit,
      commit_plan_ms: explored.latencies.commitPlan,
    };

    // ---- explore: the adaptive interpretation, and "which one did you mean?" ---------------
    check(norms.includes("adaptive"), `the norm chooser offers adaptive: ${norms}`);
    check(await page.$eval("#ask-row", (x) => x.hidden), "the query option is hidden under a fixed norm");
    check(!explored.belief, "no belief before an adaptive correction");
    await page.check('input[name="norm"][value="adaptive"]');
    check(!(await page.$eval("#ask-row", (x) => x.hidden)), "the query option shows under adaptive");
    await page.check("#ask");
    await pickWaypoint(page, 3);
    await dragCup(page, 6, [0, -4]);
    const adaptivePreview = { ...(await drawnPreview(page)), norm: "adaptive" };
    await page.click("#correct");
    await idle(page, "ask");
    const asked = await state(page);
    check(asked.query && asked.query.norms && asked.query.norms.length === 2, "a query of two interpretations");
    check(asked.drawn.options && asked.drawn.options.length === 2, "both interpretations are drawn");
    check(asked.drawn.corrected === null, "the mixture gives way to the two interpretations");
    check(asked.belief && asked.belief.candidates.length >= 2, "the belief is shown");
    const beliefRows = await page.$$eval("#belief .belief-row", (xs) => xs.length);
    check(beliefRows === asked.belief.candidates.length, `one bar per candidate: ${beliefRows}`);
    await shot(page, "studio-explore-ask.png");
    const velocity = asked.query.norms.indexOf("velocity");
    const pick = velocity >= 0 ? velocity : 0;
    await page.click(`#answer-${pick}`);
    await idle(page, "correct");
    const answered = await state(page);
    check(JSON.stringify(answered.belief.probabilities) !== JSON.stringify(asked.belief.probabilities), "the answer moved the belief");
    const chosen = answered.belief.candidates.indexOf(asked.query.norms[pick]);
    check(answered.belief.probabilities[chosen] > asked.belief.probabilities[chosen], "the chosen interpretation gained");
    result.adaptive = {
      preview: adaptivePreview,
      norms: asked.query.norms,
      asked: asked.belief,
      choice: pick,
      answered: answered.belief,
    };
    result.explore = {
      token: explored.token,
      previews: [first, second],
      iterations: answered.iteration,
      weights: afterWeights,
    };

    // ---- placing the cup precisely (study-conflict) -------------------------------------
    result.placing = await placing(browser);
    result.release = await previewOnRelease(browser);

    // ---- study ------------------------------------------------------------------------
    await page.goto(server.url);
    await waitFor(page, () => window.amendState.ready && document.getElementById("participant"), undefined, "the start screen");
    await layoutFits(page, "the start screen");
    await shot(page, "studio-start.png");
    // No label: the message in plain words, over the start screen; cleared when the retry starts.
    await page.click("#start-study");
    await waitFor(page, () => window.amendState.error !== null, undefined, "the start screen's message");
    const missing = await page.textContent("#message-text");
    check(missing === "Please type the participant's label first, e.g. P07.", `the message for a missing label: ${missing}`);
    check(await onTop(page, "#message"), "the message is over the start screen");
    check(!(await page.isVisible("#toast")), "no toast besides the message");
    await shot(page, "studio-message.png");
    await page.fill("#participant", "E2E01");
    await page.click("#start-study");
    await idle(page, "goal");
    check(!(await messageShown(page)), "the message is cleared once the session started");
    // The consent and demographics before anything else: Continue only once the
    // acknowledgement is ticked; a required question left out is said over the screen.
    await waitFor(page, () => window.amendState.intake && !document.getElementById("start").hidden, undefined, "the consent screen");
    check(await page.$eval("#intake-submit", (b) => b.disabled), "Continue waits for the acknowledgement");
    check(await onTop(page, "#consent-ack"), "the acknowledgement is over the page");
    await shot(page, "studio-consent.png");
    await layoutFits(page, "the consent screen");
    await page.check("#consent-ack");
    await page.fill("#demo-age", "34");
    await page.click("#intake-submit");
    await waitFor(page, () => window.amendState.error !== null, undefined, "the message for a required question");
    const unanswered = await page.textContent("#message-text");
    check(unanswered === "Please answer: How often have you used or programmed a robot?.", `the message: ${unanswered}`);
    check(await onTop(page, "#message"), "the message is over the consent screen");
    await page.check("#demo-robots-0");
    await page.click("#intake-submit");
    await waitFor(page, () => !window.amendState.intake && !window.amendState.busy, undefined, "the consent and answers saved");
    await idle(page, "goal");
    check(await page.$eval("#start", (s) => s.hidden) && !(await messageShown(page)), "the screen and the message gone");
    result.practice = await practiceRound(page);
    const goalState = await state(page);
    check(goalState.error === null && goalState.progress === progress(goalState, "the goal"), `the progress at the goal: ${goalState.progress}`);
    await idle(page, "goal");
    check(JSON.stringify(goalState.legend) === JSON.stringify(["goal", "zone"]), `the legend at the goal names what is drawn: ${goalState.legend}`);
    await layoutFits(page, "the goal");
    const goalText = await page.textContent("#panel");
    await shot(page, "studio-study-goal.png");
    await page.click("#begin");
    await idle(page, "correct");
    const studyStart = await state(page);
    const shownText = await page.evaluate(() => document.body.innerText);
    check(!/euclid|velocit|rbf|norm/i.test(shownText), `a participant sees no norm names: ${shownText}`);
    check(!(await page.$('input[name="norm"]')), "a participant cannot choose the norm");
    const firstProgress = progress(studyStart, `correction 1 of ${studyStart.maxCorrections}`);
    check(studyStart.progress === firstProgress && (await page.textContent("#progress")) === firstProgress, `the progress: ${studyStart.progress}`);
    check((await lines(page, "#progress")) === 1 && (await lines(page, "#waypoint-output")) === 1, "the progress and the waypoint's number each on one line");
    check(await onTop(page, "#progress"), "the progress is visible");
    check(JSON.stringify(studyStart.legend) === JSON.stringify(["plan", "zone"]), `the legend while correcting, before a drag: ${studyStart.legend}`);
    await layoutFits(page, "correcting");
    // "It's right now" with no correction asks first; No goes back, and nothing is stopped.
    await page.click("#stop");
    await waitFor(page, () => window.amendState.confirming !== null, undefined, "the question before stopping");
    const question = await page.textContent("#confirm-text");
    check(question === "You have not corrected the robot yet. Is its motion right as it is?", `the question: ${question}`);
    check((await onTop(page, "#confirm-yes")) && (await onTop(page, "#confirm-no")), "Yes and No over the page");
    await shot(page, "studio-confirm.png");
    await layoutFits(page, "the question before stopping");
    await page.click("#confirm-no");
    await idle(page, "correct");
    check(!(await page.isVisible("#confirm")), "the question is gone");
    // Out of reach: the cup dragged far away along the table, the message in plain words; back
    // within reach, the next accepted move clears it. Nothing refused is stored.
    const refused = [];
    {
      const s = await state(page);
      const [x0, y0] = s.drawn.cupScreen;
      await page.mouse.move(x0, y0);
      await page.mouse.down();
      for (let k = 1; k <= 14 && refused.length === 0; k++) {
        await page.mouse.move(x0, y0 - 25 * k);
        await waitFor(page, () => !window.amendState.busy, undefined, `far move ${k} answered`);
        const now = await state(page);
        if (now.error) refused.push(now.dragTarget);
      }
      check(refused.length === 1, "a move out of the arm's reach was refused");
      const far = await state(page);
      check(far.error === "The robot cannot reach that far. Move the cup a little closer.", `the message out of reach: ${far.error}`);
      check(/out of reach|cannot bring the cup/.test(far.errorDetail), `the server's own words kept for the experimenter: ${far.errorDetail}`);
      check(!/\[|IK|Failed to fetch/.test(await page.textContent("#message-text")), "no vectors or jargon in the message");
      check(await onTop(page, "#message"), "the message is visible");
      await shot(page, "studio-out-of-reach.png");
      const accepted = far.latencies.drag.length;
      await page.mouse.move(x0, y0 - 10);
      await waitFor(page, (n) => window.amendState.latencies.drag.length > n && !window.amendState.busy, accepted, "the move back within reach drawn");
      await page.mouse.up();
      check((await state(page)).error === null && !(await messageShown(page)), "the message is cleared by the accepted move");
    }
    await dragCup(page, 16, [2, 3]);
    const studyPreview = await drawnPreview(page);
    await shot(page, "studio-study-correct.png");
    await page.click("#correct");
    await idle(page, "rate");
    await shot(page, "studio-study-rate.png");
    await layoutFits(page, "the ratings");
    await page.check("#rating-corrected-6");
    await page.check("#rating-planned-3");
    await page.click("#submit-ratings");
    await idle(page, "correct");
    const rated = await state(page);
    check(rated.iteration === 1, "the study counted one correction");
    check(rated.progress === progress(rated, `correction 2 of ${rated.maxCorrections}`), `the progress after one correction: ${rated.progress}`);

    // ---- the connection lost mid-drag, and back -------------------------------------------
    const port = Number(new URL(server.url).port);
    await kill(server);
    log("server killed (SIGKILL) before a drag");
    await nudgeCup(page, [6, 4]);
    await waitFor(page, () => !window.amendState.connected, undefined, "the connection banner");
    const lostTarget = (await state(page)).dragTarget;
    const banner = await page.textContent("#connection");
    check(banner === "Connection lost, trying again...", `the banner: ${banner}`);
    check(await onTop(page, "#connection"), "the banner is visible");
    check(!/Failed to fetch/.test(await page.evaluate(() => document.body.innerText)), "no 'Failed to fetch' on the page");
    await shot(page, "studio-connection.png");
    const before = (await state(page)).latencies.drag.length;
    server = await startServer(DB, null, STUDY, port);
    log(`server back on port ${port}`);
    await waitFor(page, (n) => window.amendState.connected && window.amendState.latencies.drag.length > n && !window.amendState.busy, before, "the banner gone and the drag through");
    const back = await state(page);
    check(!(await page.isVisible("#connection")) && back.error === null, "no banner and no message once the server answers");
    check(JSON.stringify(back.dragTarget) === JSON.stringify(lostTarget), "the drag sent is the one made while the server was away");

    // ---- kill the server mid-session, start it again, resume ------------------------------
    await kill(server);
    log("server killed (SIGKILL)");
    server = await startServer(DB, null, STUDY);
    log(`server restarted at ${server.url}`);
    await page.goto(`${server.url}?session=${rated.token}`);
    await idle(page, "correct");
    const resumed = await state(page);
    check(resumed.token === rated.token, "the same session");
    check(resumed.iteration === rated.iteration, `the iteration resumed: ${resumed.iteration} vs ${rated.iteration}`);
    check(resumed.block.position === rated.block.position, "the block resumed");
    check(JSON.stringify(resumed.plan) === JSON.stringify(rated.plan), "the plan resumed exactly");
    // Finish the part: "It's right now", then the six statements.
    await page.click("#stop");
    await idle(page, "statements");
    const statementCount = await page.$$eval("fieldset.likert", (xs) => xs.length);
    const answers = Array.from({ length: statementCount }, (_, k) => 1 + ((k * 3) % 7));
    for (let k = 0; k < statementCount; k++) await page.check(`#statement-${k + 1}-${answers[k]}`);
    await shot(page, "studio-study-statements.png");
    await layoutFits(page, "the statements");
    await page.click("#submit-statements");
    await idle(page, "goal");
    const next = await state(page);
    check(next.block.part === 2 && !next.block.practice, "the next part begins with its goal");
    check(next.block.label !== studyStart.block.label, "the parts have different labels");
    check(next.progress === progress(next, "the goal"), `the second part's progress: ${next.progress}`);
    // The second part: "It's right now" at once, and Yes.
    await page.click("#begin");
    await idle(page, "correct");
    await page.click("#stop");
    await waitFor(page, () => window.amendState.confirming !== null, undefined, "the question before stopping");
    await page.click("#confirm-yes");
    await idle(page, "statements");
    // Its statements, and the session is done.
    for (let k = 0; k < statementCount; k++) await page.check(`#statement-${k + 1}-4`);
    await page.click("#submit-statements");
    await idle(page, "done");
    const done = await state(page);
    check(done.progress === "All 2 parts done", `the progress at the end: ${done.progress}`);
    check((await page.textContent("#panel")).includes("The session is complete"), "the page thanks the participant");
    await shot(page, "studio-study-done.png");
    await layoutFits(page, "the end");
    // The console's errors, but the refusals and the lost connection the test caused itself.
    const expected = /Failed to load resource: (the server responded with a status of (400|422)|net::ERR_CONNECTION_REFUSED)/;
    const unexpected = consoleErrors.filter((e) => !expected.test(e));
    check(unexpected.length === 0, `no errors in the page's console: ${unexpected.join("; ")}`);

    // ---- a studio that asks for its access code ------------------------------------------
    const code = "e2e-access-code-0123456789abcdef";
    const gatedServer = await startServer(join(DIR, "access.sqlite"), code);
    try {
      check(gatedServer.link === `${gatedServer.url}?token=${code}`, `the printed link carries the code: ${gatedServer.link}`);
      const gated = await browser.newPage();
      const refused = await gated.goto(gatedServer.url);
      check(refused.status() === 401, `the page without the code: ${refused.status()}`);
      check((await refused.text()).includes("needs the link with its access code"), "the refusal says how to get in");
      await gated.goto(gatedServer.link);
      await waitFor(gated, () => window.amendState.ready, undefined, "the start screen, through the link");
      check(!gated.url().includes("token="), `the code is kept off the address bar: ${gated.url()}`);
      const cookies = await browser.cookies(gatedServer.url);
      const cookie = cookies.find((c) => c.value === code);
      check(cookie && cookie.httpOnly && cookie.sameSite === "Strict", `the code's cookie: ${JSON.stringify(cookies)}`);
      await gated.click("#explore");
      await idle(gated, "correct");
      await gated.reload();
      await idle(gated, "correct");
      // The code lost (here: the cookie cleared), the next call is refused and the page says so.
      await browser.clearCookies();
      await nudgeCup(gated, [10, 10]);
      await waitFor(gated, () => window.amendState.locked, undefined, "the page's message for a lost access code");
      const shown = await gated.textContent("#locked");
      check(shown.includes("This page needs the link with its access code from the experimenter's screen."), `the message: ${shown}`);
      check(await gated.isVisible("#locked"), "the message is shown");
      await gated.close();
    } finally {
      await kill(gatedServer);
    }
    log("access code: refused without it, let in by the link, the page's message when lost");

    result.study = {
      token: rated.token,
      goal_text: goalText,
      first_label: studyStart.block.label,
      preview: studyPreview,
      ratings: [6, 3],
      statements: answers,
      resumed: { iteration: resumed.iteration, block: resumed.block.position, phase: resumed.phase },
      refused,
      lost_target: lostTarget,
      intake: { age: 34, robots: "never" },
    };
    result.webgl = webgl;
    result.db = DB;
    writeFileSync(OUT, JSON.stringify(result, null, 1));
    const l = result.latency;
    log(`drag: page median ${median(l.drag_ms).toFixed(2)} ms, server median ${median(l.drag_server_ms).toFixed(2)} ms over ${l.drag_ms.length} moves`);
    log(`commit to new plan drawn: median ${median(l.commit_ms).toFixed(2)} ms (planning ${median(l.commit_plan_ms).toFixed(2)} ms) over ${l.commit_ms.length} corrections`);
  } finally {
    await browser.close();
    await kill(server);
  }
}

main().then(
  () => log("passed"),
  (e) => {
    console.error(`studio e2e failed: ${e.stack || e}`);
    process.exit(1);
  },
);
