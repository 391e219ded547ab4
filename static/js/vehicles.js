// Vehicles on the map: a symbol rotated to the heading, the name and battery,
// a colour per status, and a trail of the last minutes that fades with age.
// Vehicles that overlap at this zoom are spread apart (spread.js).

import { turnsWithHeading, vehicleSvg } from "./icons.js";
import { batteryText, clock, escapeHtml, STATUS_COLOURS, statusOf } from "./status.js";

const TRAIL_MINUTES = 5;
const TRAIL_BANDS = 5; // one polyline per band, older bands fainter
const BATTERY_LOW = 25;

export class VehicleLayer {
  constructor(map, offlineAfter, onSelect, spreader) {
    this.map = map;
    this.offlineAfter = offlineAfter;
    this.onSelect = onSelect;
    this.markers = new Map();
    this.trails = new Map();
    this.trailLayer = L.layerGroup().addTo(map);
    this.selected = null;
    this.spreader = spreader;
    spreader?.add(() => this.faces());
  }

  // What the spreader moves: each vehicle's picture; the station first in a pile.
  faces() {
    return [...this.markers.values()].filter((entry) => entry.vehicle).map((entry) => ({
      marker: entry.marker,
      face: this.element(entry.vehicle.id),
      order: entry.vehicle.kind === "charging_station" ? 0 : 1,
      name: entry.vehicle.name,
    }));
  }

  // The vehicle's picture on the map (where the farmer sees it, spread or not).
  element(id) {
    return this.markers.get(id)?.marker.getElement()?.querySelector(".vehicle") || null;
  }

  upsert(vehicle) {
    let entry = this.markers.get(vehicle.id);
    if (vehicle.lat == null || vehicle.lon == null) {
      if (entry) entry.vehicle = vehicle;
      return;
    }
    if (!entry) {
      entry = this.create(vehicle);
      this.markers.set(vehicle.id, entry);
    }
    const moved = !entry.vehicle || entry.vehicle.lat !== vehicle.lat || entry.vehicle.lon !== vehicle.lon;
    entry.vehicle = vehicle;
    entry.marker.setLatLng([vehicle.lat, vehicle.lon]);
    if (moved) {
      this.addTrailPoint(vehicle.id, clock.serverNow(), vehicle.lat, vehicle.lon);
      this.spreader?.soon();
    }
    this.paint(entry);
  }

  create(vehicle) {
    const icon = L.divIcon({
      className: "vehicle-icon",
      html: `<div class="vehicle" data-vehicle="${vehicle.id}" data-kind="${vehicle.kind}"
        data-name="${escapeHtml(vehicle.name)}" role="button" tabindex="0"
        aria-label="${escapeHtml(vehicle.name)}">
        <div class="vehicle-body">${vehicleSvg(vehicle.kind)}</div>
        <div class="vehicle-label"><span class="name">${escapeHtml(vehicle.name)}</span>
        <span class="battery"></span></div></div>`,
      iconSize: [44, 44],
      iconAnchor: [22, 22],
    });
    const marker = L.marker([vehicle.lat, vehicle.lon], { icon, keyboard: false,
      zIndexOffset: vehicle.kind === "charging_station" ? 1000 : 1500 }).addTo(this.map);
    marker.on("click", () => this.onSelect(vehicle.id));
    marker.on("add", () => this.paint(this.markers.get(vehicle.id)));
    const element = marker.getElement();
    element.addEventListener("keydown", (event) => {
      if (event.key === "Enter" || event.key === " ") this.onSelect(vehicle.id);
    });
    return { marker, vehicle: null };
  }

  // Change the existing element rather than replacing the icon: a new icon
  // would swallow a tap that lands while an update arrives.
  paint(entry) {
    if (!entry || !entry.vehicle) return;
    const element = entry.marker.getElement();
    if (!element) return;
    const vehicle = entry.vehicle;
    const root = element.querySelector(".vehicle");
    const status = statusOf(vehicle, this.offlineAfter);
    root.className = `vehicle status-${status}${this.selected === vehicle.id ? " selected" : ""}`;
    root.dataset.status = status;
    root.dataset.lat = vehicle.lat;
    root.dataset.lon = vehicle.lon;
    root.dataset.heading = vehicle.heading ?? "";
    const heading = turnsWithHeading(vehicle.kind) ? vehicle.heading || 0 : 0;
    root.querySelector(".vehicle-body").style.transform = `rotate(${heading}deg)`;
    const battery = root.querySelector(".battery");
    battery.textContent = batteryText(vehicle.battery);
    battery.hidden = vehicle.battery == null; // a station with no battery shows none
    battery.classList.toggle("low", vehicle.battery != null && vehicle.battery < BATTERY_LOW);
    for (const band of this.trails.get(vehicle.id)?.lines || []) {
      band.setStyle({ color: STATUS_COLOURS[status] });
    }
  }

  repaintAll() {
    for (const entry of this.markers.values()) this.paint(entry);
    this.fadeTrails();
  }

  select(id) {
    this.selected = id;
    this.repaintAll();
  }

  vehicle(id) {
    return this.markers.get(id)?.vehicle;
  }

  // --- trails ---
  prefillTrail(id, points) {
    const trail = this.trail(id);
    trail.points = points.map((p) => [Date.parse(p.t), p.lat, p.lon]).concat(trail.points);
    this.drawTrail(id);
  }

  addTrailPoint(id, t, lat, lon) {
    this.trail(id).points.push([t, lat, lon]);
    this.drawTrail(id);
  }

  trail(id) {
    if (!this.trails.has(id)) {
      const lines = [];
      for (let band = 0; band < TRAIL_BANDS; band += 1) {
        const opacity = 0.15 + (0.7 * (band + 1)) / TRAIL_BANDS;
        lines.push(L.polyline([], { weight: 3, opacity, interactive: false, className: "trail" })
          .addTo(this.trailLayer));
      }
      this.trails.set(id, { points: [], lines });
    }
    return this.trails.get(id);
  }

  drawTrail(id) {
    const trail = this.trails.get(id);
    const now = clock.serverNow();
    const span = TRAIL_MINUTES * 60_000;
    trail.points = trail.points.filter(([t]) => now - t <= span);
    const bands = trail.lines.map(() => []);
    trail.points.forEach(([t, lat, lon], index) => {
      const band = Math.min(TRAIL_BANDS - 1, Math.floor(((span - (now - t)) / span) * TRAIL_BANDS));
      bands[band].push([lat, lon]);
      // Repeat the joint so neighbouring bands meet without a gap.
      const next = trail.points[index + 1];
      if (next) {
        const nextBand = Math.min(TRAIL_BANDS - 1, Math.floor(((span - (now - next[0])) / span) * TRAIL_BANDS));
        if (nextBand !== band) bands[nextBand].push([lat, lon]);
      }
    });
    trail.lines.forEach((line, band) => line.setLatLngs(bands[band]));
  }

  fadeTrails() {
    for (const id of this.trails.keys()) this.drawTrail(id);
  }
}
