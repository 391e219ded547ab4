// What the farmer needs to know about a vehicle at a glance: one status word,
// judged in the browser too, so a vehicle turns grey OFFLINE_AFTER seconds
// after its last report even if no message says so (the link may be the one down).

import { clock as clockOfDay, date, percent } from "./format.js";

const CHARGING = new Set(["charging", "plugging", "plugged", "unplugging"]);
const HOLDING = new Set(["holding", "stopped"]);
const MOVING = new Set(["going_to_field", "following_leader", "following_waypoints",
  "going_to_charging_station", "driving", "moving_to_robot", "returning_cable"]);

export const STATUS_WORDS = {
  moving: gettext("Moving"), idle: gettext("Idle"), charging: gettext("Charging"),
  holding: gettext("Holding"), offline: gettext("Offline"), error: gettext("Error"),
};

// What vehicles and tasks report as identifiers, in the farmer's words.
const STATE_WORDS = {
  idle: gettext("idle"), driving: gettext("driving"), holding: gettext("holding"),
  stopped: gettext("stopped"), error: gettext("error"), charging: gettext("charging"),
  plugging: gettext("plugging the cable in"), plugged: gettext("plugged in"),
  unplugging: gettext("unplugging"), at_wall: gettext("cable at the wall"),
  moving_to_robot: gettext("moving the cable to the robot"),
  returning_cable: gettext("putting the cable back"),
  going_to_field: gettext("going to the field"), following_leader: gettext("following the leader"),
  following_waypoints: gettext("following waypoints"),
  going_to_charging_station: gettext("going to the charging station"),
  asking_plug: gettext("asking to be plugged in"), asking_unplug: gettext("asking to be unplugged"),
  charging_failed: gettext("charging failed"), no_rtk_fix: gettext("no RTK fix"),
  link_lost: gettext("link to the leader lost"), farm_boundary: gettext("at the farm boundary"),
  waiting_for_leader: gettext("waiting for the leader"),
  too_close_to_leader: gettext("too close to the leader"),
  queued: gettext("queued"), sent: gettext("sent"), running: gettext("running"),
  succeeded: gettext("succeeded"), failed: gettext("failed"), cancelled: gettext("cancelled"),
  superseded: gettext("superseded"), expired: gettext("expired"),
  work: gettext("work"), to_field: gettext("to field"), to_charging_station: gettext("to charging station"),
};

// Server clock minus ours, refreshed from every message that carries server_time.
export const clock = {
  offsetMs: 0,
  sync(serverTime) {
    if (serverTime) this.offsetMs = Date.parse(serverTime) - Date.now();
  },
  serverNow() {
    return Date.now() + this.offsetMs;
  },
};

export function isOnline(vehicle, offlineAfterS) {
  if (!vehicle.online || !vehicle.last_seen) return false;
  return clock.serverNow() - Date.parse(vehicle.last_seen) <= offlineAfterS * 1000;
}

export function statusOf(vehicle, offlineAfterS) {
  if (!isOnline(vehicle, offlineAfterS)) return "offline";
  if (vehicle.state === "error") return "error";
  if (CHARGING.has(vehicle.state)) return "charging";
  if (vehicle.stop || HOLDING.has(vehicle.state)) return "holding";
  // A station reports no speed of its arm: its state says whether the cable moves.
  const bySpeed = vehicle.speed != null && vehicle.kind !== "charging_station";
  if (bySpeed ? Math.abs(vehicle.speed) > 0.1 : MOVING.has(vehicle.state)) {
    return "moving";
  }
  return "idle";
}

export function words(text) {
  if (!text) return "";
  const plain = STATE_WORDS[text] || String(text).replaceAll("_", " ");
  return plain.charAt(0).toUpperCase() + plain.slice(1);
}

export function ago(iso) {
  if (!iso) return gettext("never");
  const seconds = Math.max(0, Math.round((clock.serverNow() - Date.parse(iso)) / 1000));
  if (seconds < 5) return gettext("just now");
  if (seconds < 60) return interpolate(gettext("%(n)s s ago"), { n: seconds }, true);
  if (seconds < 3600) return interpolate(gettext("%(n)s min ago"), { n: Math.round(seconds / 60) }, true);
  if (seconds < 86400) return interpolate(gettext("%(n)s h ago"), { n: Math.round(seconds / 3600) }, true);
  return date(iso);
}

export function batteryText(battery) {
  return percent(battery);
}

export function escapeHtml(text) {
  return String(text ?? "").replace(/[&<>"']/g, (c) => ({
    "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;",
  })[c]);
}

// The same colours as the stylesheet, for map lines (SVG attributes take no CSS variables).
export const STATUS_COLOURS = {
  moving: "#1e8e3e", idle: "#1a73e8", charging: "#c88a00", holding: "#e8710a",
  offline: "#80868b", error: "#d93025",
};

// "14:05": the time of day a farmer reads on a clock (24 h), in the browser's zone.
export function clockTime(iso) {
  return clockOfDay(iso);
}

// "Stopped by farmer (Stop all) at 14:05", or "" when no Stop is in force.
export function stopText(vehicle) {
  const note = vehicle.stopped;
  if (!vehicle.stop) return "";
  return stopWords(note);
}

// "Stopped by farmer (Stop all) at 14:05": who stopped it, how and when, as far as known.
export function stopWords(note) {
  if (!note) return gettext("Stopped");
  let text = note.by ? interpolate(gettext("Stopped by %(by)s"), { by: note.by }, true) : gettext("Stopped");
  if (note.how && note.how !== "Stop") text += ` (${note.how === "Stop all" ? gettext("Stop all") : note.how})`;
  if (note.at) text = interpolate(gettext("%(stopped)s at %(at)s"), { stopped: text, at: clockTime(note.at) }, true);
  return text;
}
