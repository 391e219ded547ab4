// How a task reads to the farmer, the same in the vehicle menu and the Tasks panel.

import { percent } from "./format.js";
import { phrase } from "./said.js";
import { clock, clockTime, isOnline } from "./status.js";

const say = (text, values) => interpolate(text, values, true);

export function isOpen(task) {
  return ["queued", "sent", "running"].includes(task.state);
}

export function currentTask(store, vehicleId) {
  const open = [...store.tasks.values()].filter((t) => t.vehicle === vehicleId && isOpen(t))
    .sort((a, b) => a.id - b.id);
  return open.find((t) => t.state !== "queued") || open[0];
}

// Following a leader has no percentage: the robot says how it is going
// ("joining (25 m to go)", "in the slot", "waiting: leader stopped").
export function progressText(task) {
  if (task.kind === "follow_leader" && task.state === "running") return phrase(task.message) || gettext("starting");
  return percent(task.progress * 100);
}

// A command not yet started that waits for its vehicle to come back, or gave up.
export function waitText(task, vehicle, offlineAfterS) {
  if (!vehicle || !["queued", "sent", "expired"].includes(task.state) || !task.expires_at) return "";
  const until = clockTime(task.expires_at);
  if (task.state === "expired") return say(gettext("not started: gave up at %(until)s"), { until });
  if (isOnline(vehicle, offlineAfterS)) return "";
  if (Date.parse(task.expires_at) <= clock.serverNow()) return say(gettext("gave up at %(until)s"), { until });
  return say(gettext("waiting for %(name)s to come back, gives up at %(until)s"), { name: vehicle.name, until });
}
