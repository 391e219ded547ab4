// The picks a command needs before it is sent (a field, a leader, a route, a
// station, a robot), what the farmer is asked to confirm, and what each pick
// means on the ground (Follow leader: which side, and after the headland turns).

import { escapeHtml } from "./status.js";

export const COMMAND_LABELS = {
  go_to_field: "Go to field",
  follow_leader: "Follow leader",
  follow_waypoints: "Follow waypoints",
  go_to_charging_station: "Go to charging station",
  plug_cable: "Plug cable",
  unplug_cable: "Unplug cable",
  stop: "Stop",
  release: "Release",
};

// The cable reaches a robot parked this close to the station (agents/behaviours/charger.py).
const CABLE_REACH_M = 15;
const STANDING_MPS = 0.2;

// Commands that need a pick before they can be sent.
export const FORMS = {
  go_to_field: fieldForm,
  follow_leader: leaderForm,
  follow_waypoints: routeForm,
  go_to_charging_station: stationForm,
  plug_cable: plugForm,
};

function options(items, label, emptyText) {
  if (!items.length) return `<option value="">${emptyText}</option>`;
  return items.map((item) => `<option value="${item.id}">${escapeHtml(label(item))}</option>`).join("");
}

function fieldForm(store) {
  return `<label>Field <select name="field_id">${options(store.fields, (f) => `${f.name} (${f.area_ha.toFixed(1)} ha)`, "No fields yet: draw one on the map")}</select></label>`;
}

function leaderForm(store) {
  const leaders = [...store.vehicles.values()].filter((v) => v.kind === "manned_tractor");
  const mode = (value, text) => `<label><input type="radio" name="mode" value="${value}"
    ${value === "back" ? "checked" : ""}><span>${text}</span></label>`;
  return `<label>Leader <select name="leader_id">${options(leaders, (v) => v.name, "No manned tractor on this farm")}</select></label>
    <fieldset class="plain"><legend>Where to follow</legend><div class="segmented">
    ${mode("back", "Behind")}${mode("left", "Left")}${mode("right", "Right")}</div></fieldset>
    <label>Distance (m) <input name="lambda_m" type="number" inputmode="decimal" value="7" step="0.5"></label>
    <p class="menu-note side-note" data-explains="follow_leader"></p>`;
}

// What the farmer's pick means: the side the robot starts on, and where it goes
// after each headland turn (it keeps to the unworked side of the field, so it
// changes sides of the tractor: docs/leader_follower.md).
export function explainFollow(form, store, robot) {
  const note = form.querySelector("[data-explains=follow_leader]");
  if (!note) return;
  const params = readParams(form);
  const leader = store.vehicles.get(params.leader_id)?.name || "the tractor";
  const metres = Number.isFinite(params.lambda_m) ? `${params.lambda_m} m` : "the distance";
  if (params.mode === "back") {
    note.textContent = `${robot.name} drives in ${leader}'s tracks, ${metres} behind it.`;
    return;
  }
  const side = params.mode;
  const other = side === "left" ? "right" : "left";
  note.textContent = `${robot.name} starts on ${leader}'s ${side}, ${metres} out, and follows`
    + ` behind on the road until ${leader} enters the field. After each headland turn it keeps`
    + ` to the unworked side of the field: on the way back down the next row it is on ${leader}'s`
    + ` ${other}, then on its ${side} again.`;
}

function routeForm(store) {
  return `<label>Route <select name="route_id">${options(store.routes, (r) => `${r.name} (${r.waypoint_count} points, ${Math.round(r.length_m)} m)`, "No routes yet: upload one")}</select></label>
    <p class="menu-note">The route is drawn on the map: check it before you confirm.</p>`;
}

function stationForm(store) {
  const stations = [...store.vehicles.values()].filter((v) => v.kind === "charging_station");
  return `<label>Charging station <select name="station_id">${options(stations, (v) => v.name, "No charging station on this farm")}</select></label>`;
}

function plugForm(store, station) {
  const robots = dockedRobots(store, station);
  return `<label>Robot <select name="robot_id">${options(robots, (v) => v.name, "No robot at the station")}</select></label>`;
}

// Robots standing within the cable's reach of the station: the ones it can plug.
export function dockedRobots(store, station) {
  if (station.lat == null) return [];
  const at = L.latLng(station.lat, station.lon);
  return [...store.vehicles.values()].filter((v) => v.kind === "robot_tractor" && v.lat != null
    && Math.abs(v.speed || 0) < STANDING_MPS && at.distanceTo([v.lat, v.lon]) <= CABLE_REACH_M);
}

export function readParams(form) {
  const params = {};
  for (const [name, value] of new FormData(form)) {
    if (value === "") continue;
    params[name] = name === "mode" ? value : Number(value);
  }
  return params;
}

export function describe(store, vehicle, command, params) {
  const byId = (items, id) => items.find((item) => item.id === id)?.name || "?";
  const vehicles = [...store.vehicles.values()];
  switch (command) {
    case "go_to_field":
      return `${vehicle.name} will drive by itself to ${byId(store.fields, params.field_id)}. Send it?`;
    case "follow_leader":
      return `${vehicle.name} will follow ${byId(vehicles, params.leader_id)} (${params.mode}, ${params.lambda_m} m). Send it?`;
    case "follow_waypoints":
      return `${vehicle.name} will drive the route ${byId(store.routes, params.route_id)} by itself. Send it?`;
    case "go_to_charging_station":
      return `${vehicle.name} will drive to ${byId(vehicles, params.station_id)} and charge. Send it?`;
    case "release":
      if (vehicle.kind === "manned_tractor") {
        return `Release ${vehicle.name}? The Stop is lifted and its driver may drive on.`;
      }
      return `Release ${vehicle.name}? The Stop is lifted, and ${vehicle.name} stays still until you give it a task.`;
    default:
      return `${COMMAND_LABELS[command]} for ${vehicle.name}?`;
  }
}
