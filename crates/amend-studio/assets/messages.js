// What the page says when an action fails, in words for the person in front of it (a study's
// participant, or the experimenter at the start screen), not the server's: no joint vectors,
// no HTTP. The server's own message stays in amendState.errorDetail for the experimenter and
// the tests.
//
// The server's errors (crates/amend-studio/src/error.rs) answer 400 for a bad request, 404 for
// a session that does not exist, 409 for an action out of its phase (or a participant label
// that is taken), 422 for a cup the arm cannot bring where it was asked, 429 for too many new
// sessions, 500 for a fault of the studio's own.

import { ACCESS_MESSAGE } from "./api.js";

// The plain-language message for `error` (thrown by api.js) when `action` failed; `action` is
// one of the keys of FAILED.
export function plainMessage(action, error) {
  const status = error.status;
  const detail = error.message || "";
  if (status === 401) return ACCESS_MESSAGE;
  if (status === 429) return "Too many sessions were started in the last minute. Please wait a minute, then try again.";
  if (status >= 500) return "Something went wrong in the studio. Please tell the experimenter.";
  if (action === "study") {
    if (status === 409) return detail; // the label is taken: the server says so in plain words
    if (/participant is missing/.test(detail)) return "Please type the participant's label first, e.g. P07.";
    if (/not a valid label/.test(detail)) return "A participant's label can have up to 40 letters, digits, spaces, dots, dashes or underscores, e.g. P07. Please type another.";
  }
  if (action === "intake" && status === 400) return "Please check your answers: one of them is not what the question asks for.";
  if (action === "drag" && status === 422) {
    if (/inside the table/.test(detail)) return "The cup cannot go into the table. Move it a little higher.";
    return "The robot cannot reach that far. Move the cup a little closer.";
  }
  if (action === "correct" && status === 422) return "The robot could not follow this correction. Please move the cup a little differently and try again.";
  if (status === 404 && action === "load") return "This session could not be found. Please ask the experimenter.";
  if (status === 409) return "The page was behind the studio; it has been brought up to date. Please go on from here.";
  return `${FAILED[action] || "That did not work."} Please try again; if it keeps happening, tell the experimenter.`;
}

// What was being done, for the message when nothing more specific applies.
const FAILED = {
  explore: "Could not start exploring.",
  study: "Could not start the session.",
  list: "Could not list the sessions.",
  load: "Could not open the session.",
  intake: "Could not save your answers.",
  begin: "Could not start teaching.",
  drag: "Could not move the cup there.",
  correct: "Could not save the correction.",
  ratings: "Could not save your ratings.",
  answer: "Could not save your answer.",
  stop: "Could not finish this part.",
  statements: "Could not save your answers.",
};

// The banner while the server does not answer.
export const CONNECTION_LOST = "Connection lost, trying again...";

// The question before "It's right now" with no correction made in the part.
export const ZERO_CORRECTIONS = "You have not corrected the robot yet. Is its motion right as it is?";
