// What the farmer needs to know about a vehicle at a glance: one status word,
// judged in the browser too, so a vehicle turns grey OFFLINE_AFTER seconds
// after its last report even if no message says so (the link may be the one down).

const CHARGING = new Set(["charging", "plugging", "plugged", "unplugging"]);
const HOLDING = new Set(["holding", "stopped"]);
const MOVING = new Set(["going_to_field", "following_leader", "following_waypoints",
  "going_to_charging_station", "driving", "moving_to_robot", "returning_cable"]);

export const STATUS_WORDS = {
  moving: "Moving", idle: "Idle", charging: "Charging", holding: "Holding",
  offline: "Offline", error: "Error",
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
  const plain = String(text).replaceAll("_", " ");
  return plain.charAt(0).toUpperCase() + plain.slice(1);
}

export function ago(iso) {
  if (!iso) return "never";
  const seconds = Math.max(0, Math.round((clock.serverNow() - Date.parse(iso)) / 1000));
  if (seconds < 60) return `${seconds} s ago`;
  if (seconds < 3600) return `${Math.round(seconds / 60)} min ago`;
  if (seconds < 86400) return `${Math.round(seconds / 3600)} h ago`;
  return new Date(iso).toLocaleDateString();
}

export function batteryText(battery) {
  return battery == null ? "–" : `${Math.round(battery)} %`;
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
  if (!iso) return "";
  return new Date(iso).toLocaleTimeString([], { hour: "2-digit", minute: "2-digit", hourCycle: "h23" });
}

// "Stopped by farmer (Stop all) at 14:05", or "" when no Stop is in force.
export function stopText(vehicle) {
  const note = vehicle.stopped;
  if (!vehicle.stop) return "";
  if (!note) return "Stopped";
  const how = note.how && note.how !== "Stop" ? ` (${note.how})` : "";
  const by = note.by ? ` by ${note.by}` : "";
  return `Stopped${by}${how}${note.at ? ` at ${clockTime(note.at)}` : ""}`;
}
