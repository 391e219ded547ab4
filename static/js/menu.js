// A vehicle's contextual menu, exactly the paper's Table 1: the commands come
// from the server (vehicle.commands), each with the picks it needs. Motion
// commands ask for confirmation; Stop never does. A viewer sees the menu but
// every button is disabled; a refusal from the server is shown in its words.

import { api } from "./api.js";
import { ago, batteryText, escapeHtml, STATUS_WORDS, statusOf, words } from "./status.js";

export const COMMAND_LABELS = {
  go_to_field: "Go to field",
  follow_leader: "Follow leader",
  follow_waypoints: "Follow waypoints",
  go_to_charging_station: "Go to charging station",
  plug_cable: "Plug cable",
  unplug_cable: "Unplug cable",
  stop: "Stop",
};

// Commands that need a pick before they can be sent.
const FORMS = {
  go_to_field: fieldForm,
  follow_leader: leaderForm,
  follow_waypoints: routeForm,
  go_to_charging_station: stationForm,
  plug_cable: plugForm,
};

export class VehicleMenu {
  constructor({ sheet, store, farmLayer, config, onClose }) {
    this.sheet = sheet;
    this.title = sheet.querySelector("h2");
    this.body = sheet.querySelector(".body");
    this.store = store;
    this.farmLayer = farmLayer;
    this.config = config;
    this.onClose = onClose;
    this.vehicleId = null;
    sheet.querySelector("[data-close]").addEventListener("click", () => this.close());
  }

  get vehicle() {
    return this.store.vehicles.get(this.vehicleId);
  }

  open(id) {
    this.vehicleId = id;
    const vehicle = this.vehicle;
    this.sheet.hidden = false;
    this.sheet.dataset.vehicle = id;
    this.title.textContent = vehicle.name;
    this.body.innerHTML = `<p class="kind">${escapeHtml(this.config.kinds[vehicle.kind] || words(vehicle.kind))}</p>
      <dl class="facts"></dl><div class="actions"></div><div class="result" aria-live="polite"></div>`;
    this.refresh();
    this.showMenu();
  }

  close() {
    this.sheet.hidden = true;
    this.vehicleId = null;
    this.farmLayer.clearPreview();
    this.onClose();
  }

  refresh() {
    const vehicle = this.vehicle;
    if (!vehicle || this.sheet.hidden) return;
    const status = statusOf(vehicle, this.config.offline_after);
    const task = currentTask(this.store, vehicle.id);
    this.body.querySelector(".facts").innerHTML = `
      <dt>Status</dt><dd><span class="chip status-${status}" data-status="${status}">${STATUS_WORDS[status]}</span>
        ${vehicle.stop ? " (stopped)" : ""}</dd>
      <dt>Battery</dt><dd class="battery-value">${batteryText(vehicle.battery)}</dd>
      <dt>Doing</dt><dd>${escapeHtml(words(vehicle.state))}</dd>
      ${vehicle.speed != null ? `<dt>Speed</dt><dd>${vehicle.speed.toFixed(1)} m/s</dd>` : ""}
      <dt>Last seen</dt><dd>${ago(vehicle.last_seen)}</dd>
      ${task ? `<dt>Task</dt><dd>${escapeHtml(COMMAND_LABELS[task.kind] || task.kind)} · ${escapeHtml(words(task.state))} · ${Math.round(task.progress * 100)} %</dd>` : ""}`;
  }

  showMenu() {
    const vehicle = this.vehicle;
    const actions = this.body.querySelector(".actions");
    this.farmLayer.clearPreview();
    if (!vehicle.commands.length) {
      actions.innerHTML = cameraView(vehicle);
      this.loadCamera();
      return;
    }
    const disabled = this.config.can_command ? "" : " disabled";
    actions.innerHTML = `<ul class="menu" aria-label="Commands for ${escapeHtml(vehicle.name)}">
      ${vehicle.commands.map((command) => `<li><button type="button" data-command="${command}"
        class="${command === "stop" ? "danger" : ""}"${disabled}>${COMMAND_LABELS[command] || words(command)}</button></li>`).join("")}
      </ul>${this.config.can_command ? "" : `<p class="menu-note">You are a ${escapeHtml(this.config.role)} of this farm: you can see the commands but not send them.</p>`}`;
    for (const button of actions.querySelectorAll("[data-command]")) {
      button.addEventListener("click", () => this.choose(button.dataset.command));
    }
  }

  choose(command) {
    this.result("");
    if (!FORMS[command]) {
      this.send(command, {});
      return;
    }
    const actions = this.body.querySelector(".actions");
    actions.innerHTML = `<form class="command-form" data-command="${command}" novalidate>
      <h3>${COMMAND_LABELS[command]}</h3>${FORMS[command](this.store, this.vehicle)}
      <div class="form-actions"><button type="button" data-back>Back</button>
      <button type="submit" class="primary">${COMMAND_LABELS[command]}…</button></div>
      <div class="confirm" hidden></div></form>`;
    const form = actions.querySelector("form");
    form.querySelector("[data-back]").addEventListener("click", () => this.showMenu());
    form.addEventListener("change", () => this.previewPick(form));
    form.addEventListener("submit", (event) => {
      event.preventDefault();
      this.confirmOrSend(form, command);
    });
    this.previewPick(form);
  }

  previewPick(form) {
    form.querySelector(".confirm").hidden = true;
    const routeId = form.elements.route_id?.value;
    const fieldId = form.elements.field_id?.value;
    if (routeId) this.farmLayer.previewRoute(this.store.routes.find((r) => String(r.id) === routeId));
    else if (fieldId) this.farmLayer.highlightField(this.store.fields.find((f) => String(f.id) === fieldId));
  }

  confirmOrSend(form, command) {
    const params = readParams(form);
    if (!this.config.motion_commands.includes(command)) {
      this.send(command, params);
      return;
    }
    const box = form.querySelector(".confirm");
    box.hidden = false;
    box.innerHTML = `<p>${escapeHtml(describe(this.store, this.vehicle, command, params))}</p>
      <div class="form-actions"><button type="button" data-cancel>Cancel</button>
      <button type="button" class="primary" data-confirm>Confirm</button></div>`;
    box.querySelector("[data-cancel]").addEventListener("click", () => { box.hidden = true; });
    box.querySelector("[data-confirm]").addEventListener("click", () => this.send(command, params));
    box.querySelector("[data-confirm]").focus();
  }

  async send(command, params) {
    const vehicle = this.vehicle;
    try {
      const task = await api("/api/v1/tasks/", { method: "POST",
        body: { vehicle: vehicle.id, kind: command, params } });
      if (task && task.id) this.store.upsertTask(task);
      this.showMenu();
      this.result(command === "stop" ? `${vehicle.name} is told to stop.`
        : `Sent: ${COMMAND_LABELS[command]}. Follow it in the task list.`, "ok");
    } catch (problem) {
      this.result(problem.message, "alert");
    }
  }

  result(text, kind = "ok") {
    const box = this.body.querySelector(".result");
    box.innerHTML = text ? `<div class="${kind}" role="${kind === "alert" ? "alert" : "status"}">${escapeHtml(text)}</div>` : "";
  }

  // The manned tractor's menu: the roof camera's latest frame, refreshed live.
  cameraUpdated(vehicleId, takenAt) {
    if (vehicleId !== this.vehicleId || this.sheet.hidden) return;
    this.loadCamera(takenAt);
  }

  loadCamera(takenAt) {
    const image = this.body.querySelector("img.camera");
    if (!image) return;
    const stamp = encodeURIComponent(takenAt || Date.now());
    const next = new Image();
    next.onload = () => {
      image.src = next.src;
      image.hidden = false;
      this.body.querySelector(".camera-missing").hidden = true;
      this.body.querySelector(".camera-time").textContent = takenAt ? `Taken ${ago(takenAt)}` : "";
    };
    next.onerror = () => {
      if (!image.src) this.body.querySelector(".camera-missing").hidden = false;
    };
    next.src = `/api/v1/vehicles/${this.vehicleId}/camera/?t=${stamp}`;
  }
}

function cameraView(vehicle) {
  return `<p class="battery-big">Battery <strong>${batteryText(vehicle.battery)}</strong></p>
    <h3>Roof camera</h3>
    <img class="camera" alt="Latest picture from ${escapeHtml(vehicle.name)}'s roof camera" hidden>
    <p class="camera-missing" hidden>No camera picture yet.</p>
    <p class="camera-time menu-note"></p>
    <p><a class="button-link" href="/cab/${vehicle.id}/">Cab screen for the tractor's tablet</a></p>`;
}

export function currentTask(store, vehicleId) {
  const open = [...store.tasks.values()].filter((t) => t.vehicle === vehicleId && isOpen(t))
    .sort((a, b) => a.id - b.id);
  return open.find((t) => t.state !== "queued") || open[0];
}

export function isOpen(task) {
  return ["queued", "sent", "running"].includes(task.state);
}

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
    <label>Distance (m) <input name="lambda_m" type="number" inputmode="decimal" value="7" step="0.5"></label>`;
}

function routeForm(store) {
  return `<label>Route <select name="route_id">${options(store.routes, (r) => `${r.name} (${r.waypoint_count} points, ${Math.round(r.length_m)} m)`, "No routes yet: upload one")}</select></label>
    <p class="menu-note">The route is drawn on the map: check it before you confirm.</p>`;
}

function stationForm(store) {
  const stations = [...store.vehicles.values()].filter((v) => v.kind === "charging_station");
  return `<label>Charging station <select name="station_id">${options(stations, (v) => v.name, "No charging station on this farm")}</select></label>`;
}

function plugForm(store) {
  const robots = [...store.vehicles.values()].filter((v) => v.kind === "robot_tractor");
  return `<label>Robot <select name="robot_id"><option value="">The robot at the station</option>
    ${robots.map((v) => `<option value="${v.id}">${escapeHtml(v.name)}</option>`).join("")}</select></label>`;
}

function readParams(form) {
  const params = {};
  for (const [name, value] of new FormData(form)) {
    if (value === "") continue;
    params[name] = name === "mode" ? value : Number(value);
  }
  return params;
}

function describe(store, vehicle, command, params) {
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
    default:
      return `${COMMAND_LABELS[command]} for ${vehicle.name}?`;
  }
}
