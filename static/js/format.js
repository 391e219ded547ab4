// The farmer's units, in the page's language: one helper for every figure a page
// shows. Speeds in km/h (the wire says m/s), lengths rounded to what matters
// (0.1 m near a vehicle, whole metres beyond 10 m, kilometres beyond 10 km),
// areas in hectares, shares in percent, the 24-hour clock; the decimal mark is
// the language's own (a comma in Norwegian). The server's twin is fleet/units.py.

const LANGUAGE = document.documentElement.lang || "en";
const NEAR_M = 10;
const FAR_M = 10_000;
const numberFormats = new Map();

export function number(value, digits = 0) {
  if (!numberFormats.has(digits)) {
    numberFormats.set(digits, new Intl.NumberFormat(LANGUAGE,
      { minimumFractionDigits: digits, maximumFractionDigits: digits, useGrouping: false }));
  }
  return numberFormats.get(digits).format(value);
}

export function speed(mps) {
  return mps == null ? "–" : `${number(mps * 3.6, 1)} km/h`;
}

export function distance(metres) {
  if (metres == null || !Number.isFinite(metres)) return "–";
  const size = Math.abs(metres);
  if (size < NEAR_M) return `${number(metres, 1)} m`;
  if (size < FAR_M) return `${number(metres, 0)} m`;
  return `${number(metres / 1000, 1)} km`;
}

export function area(hectares) {
  if (hectares == null) return "–";
  return `${number(hectares, Math.abs(hectares) < 1 ? 2 : 1)} ha`;
}

// 0–100 (battery, progress), whole percent.
export function percent(value) {
  return value == null ? "–" : `${number(value, 0)} %`;
}

// "14:05" (or with seconds): the time of day on a 24-hour clock, in the browser's zone.
export function clock(when, { seconds = false } = {}) {
  if (!when) return "";
  return new Date(when).toLocaleTimeString(LANGUAGE, { hour: "2-digit", minute: "2-digit",
    ...(seconds ? { second: "2-digit" } : {}), hourCycle: "h23" });
}

export function date(when) {
  return when ? new Date(when).toLocaleDateString(LANGUAGE) : "";
}

// "4 min" / "1 h 20 min": how long something still takes.
export function duration(seconds) {
  if (seconds == null || !Number.isFinite(seconds)) return "–";
  const minutes = Math.round(seconds / 60);
  if (seconds < 60) return `${Math.round(seconds)} s`;
  if (minutes < 60) return `${minutes} min`;
  return `${Math.floor(minutes / 60)} h ${minutes % 60} min`;
}

