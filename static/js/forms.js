// The picks a command needs before it is sent (a field, a leader, a route, a
// station, a robot), what the farmer is asked to confirm, and what each pick
// means on the ground (Follow leader: which side, and after the headland turns).

import { area, distance, number } from "./format.js";
import { escapeHtml } from "./status.js";

export const COMMAND_LABELS = {
  go_to_field: gettext("Go to field"),
  follow_leader: gettext("Follow leader"),
  follow_waypoints: gettext("Follow waypoints"),
  go_to_charging_station: gettext("Go to charging station"),
  plug_cable: gettext("Plug cable"),
  unplug_cable: gettext("Unplug cable"),
  stop: gettext("Stop"),
  release: gettext("Release"),
};

// The side the farmer picked, in the same words as its button ("Behind" asks "behind").
const MODE_BUTTONS = { back: gettext("Behind"), left: gettext("Left"), right: gettext("Right") };
export const MODE_WORDS = { back: gettext("behind"), left: gettext("left"), right: gettext("right") };
const say = (text, values) => interpolate(text, values, true);
// A distance the farmer typed reads back as typed: "7 m", "7,5 m".
const asTyped = (metres) => `${number(metres, Number.isInteger(metres) ? 0 : 1)} m`;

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
  return `<label>${gettext("Field")} <select name="field_id">${options(store.fields, (f) => `${f.name} (${area(f.area_ha)})`, gettext("No fields yet: draw one on the map"))}</select></label>`;
}

function leaderForm(store) {
  const leaders = [...store.vehicles.values()].filter((v) => v.kind === "manned_tractor");
  const mode = (value, text) => `<label><input type="radio" name="mode" value="${value}"
    ${value === "back" ? "checked" : ""}><span>${text}</span></label>`;
  return `<label>${gettext("Leader")} <select name="leader_id">${options(leaders, (v) => v.name, gettext("No manned tractor on this farm"))}</select></label>
    <fieldset class="plain"><legend>${gettext("Where to follow")}</legend><div class="segmented">
    ${mode("back", MODE_BUTTONS.back)}${mode("left", MODE_BUTTONS.left)}${mode("right", MODE_BUTTONS.right)}</div></fieldset>
    <label>${gettext("Distance (m)")} <input name="lambda_m" type="number" inputmode="decimal" value="7" step="0.5"></label>
    <p class="menu-note side-note" data-explains="follow_leader"></p>`;
}

// What the farmer's pick means: the side the robot starts on, and where it goes
// after each headland turn (it keeps to the unworked side of the field, so it
// changes sides of the tractor: docs/leader_follower.md).
export function explainFollow(form, store, robot) {
  const note = form.querySelector("[data-explains=follow_leader]");
  if (!note) return;
  const params = readParams(form);
  const leader = store.vehicles.get(params.leader_id)?.name || gettext("the tractor");
  const metres = Number.isFinite(params.lambda_m) ? asTyped(params.lambda_m) : gettext("the distance");
  const values = { robot: robot.name, leader, metres };
  if (params.mode === "back") {
    note.textContent = say(gettext("%(robot)s drives in %(leader)s's tracks, %(metres)s behind it."), values);
    return;
  }
  values.side = MODE_WORDS[params.mode];
  values.other = MODE_WORDS[params.mode === "left" ? "right" : "left"];
  note.textContent = say(gettext("%(robot)s starts on %(leader)s's %(side)s, %(metres)s out, and follows behind on the road until %(leader)s enters the field. After each headland turn it keeps to the unworked side of the field: on the way back down the next row it is on %(leader)s's %(other)s, then on its %(side)s again."), values);
}

function routeForm(store) {
  return `<label>${gettext("Route")} <select name="route_id">${options(store.routes, routeName, gettext("No routes yet: upload one"))}</select></label>
    <p class="menu-note">${gettext("The route is drawn on the map: check it before you confirm.")}</p>`;
}

export function routeName(route) {
  return say(gettext("%(name)s (%(points)s points, %(length)s)"),
    { name: route.name, points: route.waypoint_count, length: distance(route.length_m) });
}

function stationForm(store) {
  const stations = [...store.vehicles.values()].filter((v) => v.kind === "charging_station");
  return `<label>${gettext("Charging station")} <select name="station_id">${options(stations, (v) => v.name, gettext("No charging station on this farm"))}</select></label>`;
}

function plugForm(store, station) {
  const robots = dockedRobots(store, station);
  return `<label>${gettext("Robot")} <select name="robot_id">${options(robots, (v) => v.name, gettext("No robot at the station"))}</select></label>`;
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
  const name = vehicle.name;
  switch (command) {
    case "go_to_field":
      return say(gettext("%(name)s will drive by itself to %(field)s. Send it?"),
        { name, field: byId(store.fields, params.field_id) });
    case "follow_leader":
      return say(gettext("%(name)s will follow %(leader)s (%(mode)s, %(metres)s). Send it?"),
        { name, leader: byId(vehicles, params.leader_id), mode: MODE_WORDS[params.mode] || params.mode,
          metres: asTyped(params.lambda_m) });
    case "follow_waypoints":
      return say(gettext("%(name)s will drive the route %(route)s by itself. Send it?"),
        { name, route: byId(store.routes, params.route_id) });
    case "go_to_charging_station":
      return say(gettext("%(name)s will drive to %(station)s and charge. Send it?"),
        { name, station: byId(vehicles, params.station_id) });
    case "release":
      if (vehicle.kind === "manned_tractor") {
        return say(gettext("Release %(name)s? The Stop is lifted and its driver may drive on."), { name });
      }
      return say(gettext("Release %(name)s? The Stop is lifted, and %(name)s stays still until you give it a task."), { name });
    default:
      return say(gettext("%(command)s for %(name)s?"), { command: COMMAND_LABELS[command], name });
  }
}
