// Map symbols as inline SVG: they draw with no network and scale on any screen.
// Vehicle symbols point up (north) and are rotated to the heading.

import { escapeHtml } from "./status.js";

const ROBOT = `<svg viewBox="0 0 44 44" aria-hidden="true">
  <path d="M22 3 L35 36 L22 29 L9 36 Z" fill="var(--c)" stroke="#fff" stroke-width="2.5" stroke-linejoin="round"/>
  <circle cx="22" cy="21" r="4" fill="#fff"/></svg>`;

const TRACTOR = `<svg viewBox="0 0 44 44" aria-hidden="true">
  <rect x="12" y="6" width="20" height="31" rx="5" fill="var(--c)" stroke="#fff" stroke-width="2.5"/>
  <path d="M16 14 L22 8 L28 14" fill="none" stroke="#fff" stroke-width="2.5" stroke-linecap="round"/>
  <rect x="5" y="24" width="7" height="13" rx="2" fill="#333" stroke="#fff" stroke-width="1.5"/>
  <rect x="32" y="24" width="7" height="13" rx="2" fill="#333" stroke="#fff" stroke-width="1.5"/></svg>`;

const CHARGER = `<svg viewBox="0 0 44 44" aria-hidden="true">
  <rect x="6" y="6" width="32" height="32" rx="8" fill="var(--c)" stroke="#fff" stroke-width="2.5"/>
  <path d="M24 10 L14 24 H21 L19 34 L30 19 H23 Z" fill="#fff"/></svg>`;

export function vehicleSvg(kind) {
  if (kind === "robot_tractor") return ROBOT;
  if (kind === "manned_tractor") return TRACTOR;
  return CHARGER;
}

// Only vehicles that drive turn with their heading; the station's bolt stays upright.
export function turnsWithHeading(kind) {
  return kind !== "charging_station";
}

export function placeIcon(place) {
  const letter = { charging_station: "⚡", parking: "P", depot: "D", field_exit: "⇥" }[place.kind] || "•";
  return L.divIcon({
    className: "place-icon",
    html: `<div class="place ${place.kind}" title="${escapeHtml(place.name)}">${letter}</div>`,
    iconSize: [26, 26],
    iconAnchor: [13, 13],
  });
}

// `also` marks one apart (the "editing" ones a farmer drags, over the saved ones).
export function pointIcon(which, also = "") {
  return L.divIcon({
    className: `point-icon ${also}`.trim(),
    html: `<div class="point ${which}">${which === "entry" ? gettext("IN") : gettext("OUT")}</div>`,
    iconSize: [28, 28],
    iconAnchor: [14, 14],
  });
}
