// The cab page: polls the tractor's state every second and shows the driver advice.
// An advice stays on screen at least hold_ms (hysteresis): the followers report at
// 5 Hz and the advice would otherwise flicker on and off at the edge of trouble.
// A more urgent advice (a lower speed) replaces it at once.

import { clock, distance, number } from "./format.js";

const config = JSON.parse(document.getElementById("cab-config").textContent);
const say = (text, values) => interpolate(text, values, true);
const LOST_AFTER_FAILURES = 3;

export function holdAdvice(held, incoming, nowMs, holdMs) {
  // held: {advice, until} ; returns the new held state.
  const current = held.advice;
  if (incoming && (!current || incoming.target_speed_kmh < current.target_speed_kmh)) {
    return { advice: incoming, until: nowMs + holdMs };
  }
  if (incoming && current && incoming.message === current.message) {
    return { advice: current, until: nowMs + holdMs };
  }
  if (nowMs >= held.until) {
    return { advice: incoming, until: incoming ? nowMs + holdMs : 0 };
  }
  return held;
}

let held = { advice: null, until: 0 };
let failures = 0;

function el(tag, className, text) {
  const node = document.createElement(tag);
  if (className) node.className = className;
  if (text !== undefined) node.textContent = text;
  return node;
}

function troubled(follower, advice) {
  return Boolean(advice && advice.followers.includes(follower.name));
}

function followerCard(follower, advice) {
  const item = el("li");
  item.dataset.follower = follower.name;
  item.dataset.trouble = String(troubled(follower, advice) || follower.saturated);
  item.append(el("div", "name", follower.name));
  const error = el("div", "slot-error");
  if (follower.slot_error_m === null || follower.slot_error_m === undefined) {
    error.textContent = "—";
  } else {
    // "0.4 m": a tenth of a metre is what a driver can act on.
    error.textContent = `${distance(Number(follower.slot_error_m))} `;
    error.append(el("small", "", gettext("from its slot")));
  }
  item.append(error);
  const flags = el("div", "flags");
  if (!follower.online) flags.append(el("span", "flag", gettext("Offline")));
  if (follower.saturated) flags.append(el("span", "flag", gettext("At its limit")));
  if (follower.waiting_for_leader) flags.append(el("span", "flag", gettext("Waiting for your position")));
  if (follower.online && !follower.saturated && !troubled(follower, advice)) {
    const inSlot = (follower.slot_error_m ?? Infinity) <= config.in_slot_m;
    flags.append(el("span", "flag plain", inSlot ? gettext("In its slot") : gettext("Behind its slot")));
  }
  const side = { back: gettext("behind"), left: gettext("left"), right: gettext("right") }[follower.mode] ?? "?";
  const lambda = follower.lambda_m == null ? "?" : number(follower.lambda_m, Number.isInteger(follower.lambda_m) ? 0 : 1);
  flags.append(el("span", "flag plain", `${side}, ${lambda} m`));
  item.append(flags);
  return item;
}

function showAdvice(state) {
  const box = document.getElementById("cab-advice");
  const advice = held.advice;
  box.replaceChildren();
  if (advice) {
    box.dataset.kind = "advice";
    // "Slow down to 6 km/h": the speed and its unit never split across lines.
    box.append(`${advice.words} `);
    box.append(el("span", "target", advice.target));
    box.append(el("span", "why", say(gettext("for %(names)s"), { names: advice.followers.join(", ") })));
  } else if (state.followers.length) {
    box.dataset.kind = "calm";
    const allInSlot = state.followers.every(
      (f) => !f.saturated && (f.slot_error_m ?? Infinity) <= config.in_slot_m,
    );
    box.textContent = allInSlot ? gettext("Followers are in their slots") : gettext("No need to slow down");
  } else {
    box.dataset.kind = "calm";
    box.textContent = gettext("No followers");
  }
}

// "by farmer (Stop all) at 14:05": who stopped this tractor and when.
export function stopWords(stop) {
  let text = stop.by ? say(gettext("Stopped by %(by)s"), { by: stop.by }) : gettext("Stopped");
  if (stop.how && stop.how !== "Stop") text += ` (${stop.how === "Stop all" ? gettext("Stop all") : stop.how})`;
  if (stop.at) text = say(gettext("%(stopped)s at %(at)s"), { stopped: text, at: clock(stop.at) });
  return text;
}

function showStop(stop) {
  const box = document.getElementById("cab-stop");
  box.hidden = !stop;
  if (!stop) return;
  document.getElementById("cab-stop-who").textContent = stopWords(stop);
  document.getElementById("cab-stop-what").textContent =
    gettext("Stay stopped until the farmer releases the Stop (Release on the map).");
}

function render(state) {
  showStop(state.tractor.stop);
  held = holdAdvice(held, state.advice, Date.now(), config.hold_ms);
  document.getElementById("cab-speed").textContent = `${number(state.tractor.speed_kmh, 1)} km/h`;
  showAdvice(state);
  const list = document.getElementById("cab-followers");
  list.replaceChildren(...state.followers.map((f) => followerCard(f, held.advice)));
  document.getElementById("cab-none").hidden = state.followers.length > 0;
  document.getElementById("cab-updated").textContent =
    say(gettext("Updated %(time)s"), { time: clock(new Date(), { seconds: true }) });
}

function showLost() {
  const box = document.getElementById("cab-advice");
  box.dataset.kind = "lost";
  box.textContent = gettext("No contact with the farm server");
  held = { advice: null, until: 0 };  // an old advice must not stay up without fresh reports
}

async function poll() {
  try {
    const answer = await fetch(config.state_url, { headers: { Accept: "application/json" } });
    if (!answer.ok) throw new Error(`HTTP ${answer.status}`);
    render(await answer.json());
    failures = 0;
  } catch (problem) {
    failures += 1;
    if (failures >= LOST_AFTER_FAILURES) showLost();
  } finally {
    setTimeout(poll, config.poll_ms);
  }
}

poll();
