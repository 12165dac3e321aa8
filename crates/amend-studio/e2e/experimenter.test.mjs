// The experimenter's view end to end in a real browser (Debian's Chromium, driven by
// playwright-core).
//
// Starts `amend studio` on a free port with a fresh database and enrols four participants
// through the participant's API (one of them corrects as the page would), then, as the
// experimenter would at /experimenter: sees the sessions and the balance, follows a session
// live (its phase moves on by itself while the participant corrects; the 3D view shows the
// cup where the participant dragged it), tries to void it without
// a reason (refused, the message shown), voids it with one, and adds two notes. It writes what
// the page showed to AMEND_E2E_OUT; crates/amend/tests/studio_browser.rs checks that against
// the database.
//
// Environment: as studio.test.mjs (AMEND_BIN, AMEND_E2E_DIR, AMEND_E2E_OUT, AMEND_SCREENSHOTS,
// CHROMIUM).

import { spawn } from "node:child_process";
import { mkdirSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";

const BIN = required("AMEND_BIN");
const DIR = required("AMEND_E2E_DIR");
const OUT = required("AMEND_E2E_OUT");
const SHOTS = process.env.AMEND_SCREENSHOTS || null;
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const DB = join(DIR, "experimenter.sqlite");
const TIMEOUT = 30_000;

function required(name) {
  const value = process.env[name];
  if (!value) {
    console.error(`experimenter e2e: set ${name}`);
    process.exit(2);
  }
  return value;
}

const log = (...parts) => console.log("experimenter e2e:", ...parts);

function check(condition, message) {
  if (!condition) throw new Error(`check failed: ${message}`);
}

function startServer() {
  return new Promise((resolve, reject) => {
    const env = { ...process.env };
    delete env.AMEND_STUDIO_TOKEN;
    const child = spawn(BIN, ["studio", "--port", "0", "--db", DB], { stdio: ["ignore", "pipe", "pipe"], env });
    let out = "";
    let err = "";
    const timer = setTimeout(() => reject(new Error(`the server printed no URL in ${TIMEOUT} ms:\n${out}\n${err}`)), TIMEOUT);
    child.stdout.on("data", (chunk) => {
      out += chunk;
      const match = out.match(/amend studio: (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (match) {
        clearTimeout(timer);
        resolve({ child, url: match[1] });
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

// The participant's API, as the participant's page calls it.
async function post(server, path, body) {
  const response = await fetch(server.url + path.replace(/^\//, ""), {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const data = await response.json();
  check(response.ok, `POST ${path}: ${response.status} ${JSON.stringify(data)}`);
  return data;
}

const consoleErrors = [];

async function waitFor(page, predicate, arg, what) {
  try {
    await page.waitForFunction(predicate, arg, { timeout: TIMEOUT, polling: 50 });
  } catch (e) {
    if (SHOTS) await page.screenshot({ path: join(SHOTS, "failure-experimenter.png") }).catch(() => {});
    const s = await page.evaluate(() => ({ error: window.experimenterState.error, selected: window.experimenterState.selected })).catch(() => null);
    throw new Error(`timed out waiting for ${what}; page state ${JSON.stringify(s)}; console errors: ${consoleErrors.join("; ") || "none"}`);
  }
}

const text = (page, selector) => page.$eval(selector, (e) => e.textContent);

async function main() {
  mkdirSync(DIR, { recursive: true });
  const server = await startServer();
  log(`server at ${server.url}`);
  const tokens = {};
  for (const participant of ["E1", "E2", "E3", "E4"]) {
    tokens[participant] = (await post(server, "/api/sessions", { mode: "study", participant })).token;
  }
  // E2 is further along: one correction, rated.
  let view = await post(server, `/api/sessions/${tokens.E2}/begin`);
  const q2 = [...view.plan.waypoints[4]];
  q2[1] += 0.15;
  await post(server, `/api/sessions/${tokens.E2}/correct`, { waypoint: 4, q: q2 });
  await post(server, `/api/sessions/${tokens.E2}/ratings`, { corrected: 5, planned: 3 });
  // E1 has begun.
  view = await post(server, `/api/sessions/${tokens.E1}/begin`);

  const browser = await chromium.launchPersistentContext(join(DIR, "profile-experimenter"), {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--enable-unsafe-swiftshader",
    ],
  });
  const result = { db: DB, tokens };
  try {
    const page = await browser.newPage();
    page.on("console", (m) => m.type() === "error" && consoleErrors.push(m.text()));
    page.on("pageerror", (e) => consoleErrors.push(String(e)));
    await page.goto(server.url + "experimenter");
    await waitFor(page, () => window.experimenterState.ready && document.querySelectorAll("#sessions tbody tr").length === 4, undefined, "four sessions listed");
    result.listed = await page.$$eval("#sessions tbody tr", (rows) => rows.map((r) => r.cells[0].textContent));
    result.balance_before = await page.$$eval("#balance tbody tr", (rows) =>
      rows.map((r) => ({ cell: Number(r.dataset.cell), participants: Number(r.querySelector(".participants").textContent), voided: Number(r.querySelector(".voided").textContent), next: r.classList.contains("next") })));
    const progressOf = (participant) => page.$eval(`#sessions tbody tr[data-token="${tokens[participant]}"] td.progress`, (e) => e.textContent);
    result.progress = { E1: await progressOf("E1"), E2: await progressOf("E2"), E3: await progressOf("E3") };
    log(`listed ${result.listed.join(", ")}; E2: ${result.progress.E2}`);

    // Follow E1 live: its phase moves on by itself while the participant corrects.
    await page.click(`#sessions tbody tr[data-token="${tokens.E1}"]`);
    await waitFor(page, () => /correcting/.test(document.getElementById("facts")?.textContent || ""), undefined, "E1 live, correcting");
    const phases = [await page.$eval("#facts dd", (e) => e.textContent)];
    await waitFor(page, () => window.experimenterState.drawn?.phase === "correct", undefined, "the 3D view drawn");
    // The participant drags the cup 5 cm down at waypoint 5: the 3D view shows where.
    const tip = view.plan.tips[5];
    const target = [tip[0], tip[1], tip[2] - 0.05];
    const dragged = await post(server, `/api/sessions/${tokens.E1}/drag`, { waypoint: 5, cup: target });
    await waitFor(page, () => window.experimenterState.drawn?.drag?.cup, undefined, "the dragged cup drawn");
    result.drawn_drag = await page.evaluate(() => window.experimenterState.drawn.drag);
    check(JSON.stringify(result.drawn_drag.cup) === JSON.stringify(target), `the drawn cup ${result.drawn_drag.cup} is the target ${target}`);
    // The share of the 3D view's pixels that are not its background.
    result.scene_drawn_share = await page.evaluate(() => {
      const source = document.getElementById("live-scene");
      const copy = document.createElement("canvas");
      copy.width = source.width;
      copy.height = source.height;
      const c = copy.getContext("2d");
      c.drawImage(source, 0, 0);
      const data = c.getImageData(0, 0, copy.width, copy.height).data;
      let drawn = 0;
      for (let i = 0; i < data.length; i += 4) {
        if (Math.abs(data[i] - 236) + Math.abs(data[i + 1] - 239) + Math.abs(data[i + 2] - 243) > 12) drawn++;
      }
      return drawn / (data.length / 4);
    });
    check(result.scene_drawn_share > 0.05, `the 3D view is drawn (${result.scene_drawn_share})`);
    if (SHOTS) {
      mkdirSync(SHOTS, { recursive: true });
      await page.screenshot({ path: join(SHOTS, "studio-experimenter-live.png") });
      log("screenshot studio-experimenter-live.png");
    }
    await post(server, `/api/sessions/${tokens.E1}/correct`, { waypoint: 5, q: dragged.q });
    await waitFor(page, () => /rating/.test(document.querySelector("#facts dd")?.textContent || ""), undefined, "E1's phase moving to rating by itself");
    phases.push(await page.$eval("#facts dd", (e) => e.textContent));
    await waitFor(page, () => window.experimenterState.drawn?.phase === "rate" && !window.experimenterState.drawn.drag, undefined, "the 3D view redrawn for rating");
    result.live_phases = phases;
    result.live_events = await page.$$eval("#events li span", (items) => items.map((i) => i.textContent));
    check(result.live_events[0].startsWith("correction"), `the newest event is the correction: ${result.live_events}`);

    // Void without a reason: refused, the message shown; then with one.
    await page.click("#void");
    await waitFor(page, () => !document.getElementById("message").hidden, undefined, "the refusal shown");
    result.void_refused = await text(page, "#message");
    check(/reason for voiding is empty/.test(result.void_refused), result.void_refused);
    const reason = "Test run: the experimenter tried the task";
    await page.fill("#void-reason", reason);
    await page.click("#void");
    await waitFor(page, (token) => document.querySelector(`#sessions tbody tr[data-token="${token}"]`)?.classList.contains("voided") && document.getElementById("message").hidden, tokens.E1, "E1 voided, the message cleared");
    check(await page.$("#restore"), "a voided session offers Restore");
    result.reason = reason;

    // Two notes.
    result.notes = ["Participant E1 was the experimenter's colleague", "Room was noisy during part 1"];
    // The second is typed while the first is still being sent: what is typed on is kept, and
    // the button waits (disabled) rather than dropping the click.
    const shown = (n) => [...document.querySelectorAll("#notes li")].some((li) => li.textContent.includes(n));
    await page.fill("#note-text", result.notes[0]);
    await page.click("#add-note");
    await page.fill("#note-text", result.notes[1]);
    await waitFor(page, shown, result.notes[0], `the note "${result.notes[0]}"`);
    check(await page.$eval("#note-text", (e) => e.value) === result.notes[1], "the note typed while the first was sent is kept");
    await page.click("#add-note");
    await waitFor(page, shown, result.notes[1], `the note "${result.notes[1]}"`);
    await waitFor(page, () => document.getElementById("note-text").value === "", undefined, "the note box emptied after adding");
    result.shown_notes = await page.$$eval("#notes li", (items) => items.map((li) => ({ kind: li.className, text: li.lastChild.textContent })));
    check(await page.$eval("#note-text", (e) => e.value) === "", "the note box is emptied after adding");
    result.balance_after = await page.$$eval("#balance tbody tr", (rows) =>
      rows.map((r) => ({ cell: Number(r.dataset.cell), participants: Number(r.querySelector(".participants").textContent), voided: Number(r.querySelector(".voided").textContent), next: r.classList.contains("next") })));
    if (SHOTS) {
      mkdirSync(SHOTS, { recursive: true });
      await page.$eval("#detail", (e) => { e.scrollTop = 0; });
      await page.screenshot({ path: join(SHOTS, "studio-experimenter.png") });
      log("screenshot studio-experimenter.png");
    }
    // The refused void is the one failed request the browser reports.
    const unexpected = consoleErrors.filter((e) => !e.includes("status of 400 (Bad Request)"));
    check(unexpected.length === 0, `console errors: ${unexpected.join("; ")}`);
    writeFileSync(OUT, JSON.stringify(result, null, 1));
  } finally {
    await browser.close();
    await kill(server);
  }
}

main().then(
  () => log("passed"),
  (e) => {
    console.error(`experimenter e2e failed: ${e.stack || e}`);
    process.exit(1);
  },
);
