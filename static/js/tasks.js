// How a task reads to the farmer, the same in the vehicle menu and the Tasks panel.

import { clock, clockTime, isOnline } from "./status.js";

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
  if (task.kind === "follow_leader" && task.state === "running") return task.message || "starting";
  return `${Math.round(task.progress * 100)} %`;
}

// A command not yet started that waits for its vehicle to come back, or gave up.
export function waitText(task, vehicle, offlineAfterS) {
  if (!vehicle || !["queued", "sent", "expired"].includes(task.state) || !task.expires_at) return "";
  const until = clockTime(task.expires_at);
  if (task.state === "expired") return `not started: gave up at ${until}`;
  if (isOnline(vehicle, offlineAfterS)) return "";
  if (Date.parse(task.expires_at) <= clock.serverNow()) return `gave up at ${until}`;
  return `waiting for ${vehicle.name} to come back, gives up at ${until}`;
}
