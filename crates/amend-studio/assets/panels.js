// The side panel and the start screen, built with DOM calls (text always via textContent).

export function el(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attributes)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v === true ? "" : v);
  }
  for (const child of children) if (child) node.append(child);
  return node;
}

// A rating scale 1..points for `statement`; ids `${key}-${value}`.
export function likert(key, statement, points, anchors, onChange) {
  const options = el("div", { class: "likert-options", role: "radiogroup", "aria-label": statement });
  for (let v = 1; v <= points; v++) {
    const id = `${key}-${v}`;
    options.append(
      el("label", { class: "likert-option", for: id },
        el("input", { type: "radio", name: key, id, value: String(v), onchange: () => onChange(v) }),
        el("span", { text: String(v) })),
    );
  }
  return el("fieldset", { class: "likert" },
    el("legend", { text: statement }),
    options,
    el("div", { class: "likert-anchors" }, el("span", { text: anchors[0] }), el("span", { text: anchors[1] })));
}

// Weights as horizontal bars around zero, with the taught weight as a tick and, for a learner
// with a belief (kalman), a band of one standard deviation either side of each weight.
export function weightBars(weights) {
  const sd = weights.sd || null;
  const reach = sd ? weights.values.map((v, k) => Math.abs(v) + sd[k]) : [];
  const all = weights.values.concat(weights.truth || [], reach).map(Math.abs);
  const range = Math.max(1e-9, ...all) * 1.1;
  const rows = weights.names.map((name, k) => {
    const value = weights.values[k];
    const bar = el("div", { class: "bar " + (value < 0 ? "negative" : "positive") });
    const share = (Math.abs(value) / range) * 50;
    bar.style.width = `${share}%`;
    bar.style.left = value < 0 ? `${50 - share}%` : "50%";
    const track = el("div", { class: "track" }, el("div", { class: "axis" }), bar);
    if (sd) {
      const band = el("div", { class: "sd", title: `standard deviation: ${sd[k].toFixed(3)}` });
      band.style.left = `${50 + ((value - sd[k]) / range) * 50}%`;
      band.style.width = `${(sd[k] / range) * 100}%`;
      track.append(band);
    }
    if (weights.truth) {
      const tick = el("div", { class: "truth", title: `taught: ${weights.truth[k]}` });
      tick.style.left = `${50 + (weights.truth[k] / range) * 50}%`;
      track.append(tick);
    }
    return el("div", { class: "weight" },
      el("span", { class: "weight-name", text: name.replace("_", " ") }),
      track,
      el("span", { class: "weight-value", text: value.toFixed(2) }));
  });
  return el("section", { class: "card", id: "weights" },
    el("h3", { text: "Learned weights" }),
    ...rows,
    weights.truth ? el("p", { class: "note", text: "Ticks: the weights being taught." }) : null,
    sd ? el("p", { class: "note", text: "Bands: one standard deviation of the learner's belief." }) : null);
}

// The adaptive interpretation's belief: one bar per candidate norm, its probability.
export function beliefBars(belief) {
  const rows = belief.candidates.map((name, k) => {
    const p = belief.probabilities[k];
    const bar = el("div", { class: "bar positive" });
    bar.style.left = "0";
    bar.style.width = `${Math.max(0, Math.min(1, p)) * 100}%`;
    return el("div", { class: "belief-row" + (name === belief.mode ? " mode" : "") },
      el("span", { class: "belief-name", text: name }),
      el("div", { class: "track" }, bar),
      el("span", { class: "belief-value", text: p.toFixed(3) }));
  });
  return el("section", { class: "card", id: "belief" },
    el("h3", { text: "Which norm your corrections follow" }),
    ...rows,
    el("p", { class: "note", text: "The adaptive interpretation's belief: the probability of each norm given your corrections and answers. Its preview is their mixture." }));
}

export function card(title, ...children) {
  return el("section", { class: "card" }, title ? el("h2", { text: title }) : null, ...children);
}

export function button(id, text, onclick, primary = false, disabled = false) {
  return el("button", { id, class: primary ? "primary" : "", onclick, disabled }, text);
}

// The first screen: explore, enrol a participant, or resume a session.
export function startScreen(sessions, actions) {
  const participant = el("input", { id: "participant", type: "text", placeholder: "e.g. P07", maxlength: "40", autocomplete: "off" });
  const unfinished = sessions.filter((s) => s.mode === "study" && !s.finished);
  const list = el("ul", { id: "resume-list" },
    ...unfinished.map((s) =>
      el("li", {},
        el("span", { text: `${s.participant} · started ${s.created_at.replace("T", " ").slice(0, 16)} UTC` }),
        button(`resume-${s.token}`, "Resume", () => actions.resume(s.token)))));
  return el("div", { class: "start-card" },
    el("h1", {}, "amend ", el("span", { text: "studio" })),
    el("p", { class: "lead", text: "Correct a robot arm's motion and watch it learn what you want." }),
    el("section", {},
      el("h2", { text: "Explore" }),
      el("p", { text: "Drag the cup at any waypoint, compare how each norm spreads your correction, and teach the robot." }),
      button("explore", "Explore", actions.explore, true)),
    el("section", {},
      el("h2", { text: "User study" }),
      el("p", { text: "Enter the participant's label to start a new study session." }),
      el("form", { class: "inline", onsubmit: (e) => { e.preventDefault(); actions.study(participant.value); } },
        participant, button("start-study", "Start", null, true))),
    unfinished.length ? el("section", {}, el("h2", { text: "Resume a study session" }), list) : null);
}

// Before the first part: the consent text and its acknowledgement, then the demographics
// questions (ids `demo-ID`, a choice's options `demo-ID-k`). `submit(answers)` is called with
// the answers by question id (unanswered ones left out); Continue is enabled once the
// acknowledgement is ticked. Returns the screen.
export function intakeScreen(intake, submit) {
  const ack = intake.consent
    ? el("input", { type: "checkbox", id: "consent-ack" })
    : null;
  const read = [];
  const questions = intake.questions.map((q) => {
    const mark = q.required ? el("span", { class: "required", text: " *", title: "required" }) : null;
    if (q.kind === "choice") {
      const options = q.choices.map((c, k) =>
        el("label", { class: "choice" },
          el("input", { type: "radio", name: `demo-${q.id}`, id: `demo-${q.id}-${k}`, value: c }),
          el("span", { text: c })));
      read.push([q, () => {
        const chosen = document.querySelector(`input[name="demo-${q.id}"]:checked`);
        return chosen ? chosen.value : null;
      }]);
      return el("fieldset", { class: "question" }, el("legend", {}, q.label, mark), el("div", { class: "choices" }, ...options));
    }
    const input = el("input", {
      id: `demo-${q.id}`, type: q.kind === "number" ? "number" : "text", autocomplete: "off",
      min: q.min ?? undefined, max: q.max ?? undefined, step: q.kind === "number" ? "any" : undefined,
      maxlength: q.kind === "text" ? "500" : undefined,
    });
    read.push([q, () => {
      const v = input.value.trim();
      if (!v) return null;
      return q.kind === "number" ? Number(v) : v;
    }]);
    return el("label", { class: "question", for: `demo-${q.id}` }, el("span", {}, q.label, mark), input);
  });
  const go = button("intake-submit", "Continue", () => {
    const answers = {};
    for (const [q, value] of read) {
      const v = value();
      if (v !== null) answers[q.id] = v;
    }
    submit(answers, read.filter(([q, value]) => q.required && value() === null).map(([q]) => q.label));
  }, true, Boolean(ack));
  if (ack) ack.addEventListener("change", () => { go.disabled = !ack.checked; });
  return el("div", { class: "start-card intake", id: "intake" },
    intake.consent ? el("section", { id: "consent" },
      el("h2", { text: "Before we start" }),
      ...intake.consent.split(/\n\s*\n/).map((p) => el("p", { text: p })),
      el("label", { class: "ack", for: "consent-ack" }, ack, el("span", { text: intake.acknowledge }))) : null,
    questions.length ? el("section", { id: "demographics" },
      el("h2", { text: "About you" }),
      ...questions,
      el("p", { class: "note", text: "* required" })) : null,
    el("div", { class: "buttons" }, go));
}
