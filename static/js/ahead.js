// What is left of a running route: drawn ahead of the robot (from where it is to
// the route's end), with the distance left and, while it moves, the time left at
// its present speed. The robot reports only a percentage, so the page finds the
// stretch of the route nearest the robot itself.

import { distance, duration } from "./format.js";

const MOVING_MPS = 0.2;
const FOLLOWS_A_ROUTE = new Set(["follow_waypoints"]);

export class RouteAhead {
  constructor(map, store) {
    this.store = store;
    this.layer = L.layerGroup().addTo(map);
    this.lines = new Map();
  }

  refresh() {
    const shown = new Set();
    for (const task of this.store.tasks.values()) {
      const ahead = this.ahead(task);
      if (!ahead) continue;
      shown.add(task.id);
      if (!this.lines.has(task.id)) {
        this.lines.set(task.id, L.polyline([], { color: "#6a1b9a", weight: 5, opacity: 0.85,
          dashArray: "2 9", lineCap: "round", className: "route-ahead", interactive: false })
          .addTo(this.layer));
      }
      this.lines.get(task.id).setLatLngs(ahead.points);
    }
    for (const [id, line] of this.lines) {
      if (!shown.has(id)) {
        line.remove();
        this.lines.delete(id);
      }
    }
  }

  // {points, metres, seconds} of a running route task, or null.
  ahead(task) {
    if (task.state !== "running" || !FOLLOWS_A_ROUTE.has(task.kind)) return null;
    const route = this.store.routes.find((r) => r.id === task.route);
    const vehicle = this.store.vehicles.get(task.vehicle);
    if (!route || route.points.length < 2 || !vehicle || vehicle.lat == null) return null;
    const here = L.latLng(vehicle.lat, vehicle.lon);
    const next = nearestSegment(route.points, here) + 1;
    const points = [here, ...route.points.slice(next).map((p) => L.latLng(p))];
    let metres = 0;
    for (let i = 1; i < points.length; i += 1) metres += points[i - 1].distanceTo(points[i]);
    const speed = Math.abs(vehicle.speed || 0);
    return { points, metres, seconds: speed > MOVING_MPS ? metres / speed : null };
  }
}

// "310 m left, about 4 min" (or just the distance while the robot stands).
export function aheadText(ahead) {
  if (!ahead) return "";
  const left = distance(ahead.metres);
  if (ahead.seconds == null) return interpolate(gettext("%(distance)s left"), { distance: left }, true);
  return interpolate(gettext("%(distance)s left, about %(time)s"),
    { distance: left, time: duration(ahead.seconds) }, true);
}

// The index of the route's segment nearest `here`, in a flat frame around it
// (a field's few hundred metres need no more).
function nearestSegment(points, here) {
  const east = Math.cos((here.lat * Math.PI) / 180) * 111_320;
  const north = 110_540;
  const flat = ([lat, lon]) => [(lon - here.lng) * east, (lat - here.lat) * north];
  let best = 0;
  let bestDistance = Infinity;
  for (let i = 0; i + 1 < points.length; i += 1) {
    const [ax, ay] = flat(points[i]);
    const [bx, by] = flat(points[i + 1]);
    const length = (bx - ax) ** 2 + (by - ay) ** 2;
    const t = length ? Math.max(0, Math.min(1, -(ax * (bx - ax) + ay * (by - ay)) / length)) : 0;
    const d = (ax + t * (bx - ax)) ** 2 + (ay + t * (by - ay)) ** 2;
    if (d < bestDistance) {
      bestDistance = d;
      best = i;
    }
  }
  return best;
}
