// The fleet page: routine management without the admin panel. Vehicles with
// their state (live), add and edit (owners), keys shown once with the command
// that provisions the vehicle, and the farm's routes and fields with a preview.

import { showAlerts } from "./alerts.js";
import { api, config as readConfig, listAll } from "./api.js";
import { CoveragePlanner } from "./coverage.js";
import { LiveLink } from "./live.js";
import { area, clock as clockOfDay, date, distance, number, speed } from "./format.js";
import { ReleaseAll } from "./release_all.js";
import { ago, batteryText, clock, escapeHtml, STATUS_WORDS, statusOf, words } from "./status.js";
import { stopAllText } from "./topbar.js";

const say = (text, values) => interpolate(text, values, true);

const config = readConfig();
const farm = encodeURIComponent(config.farm.slug);
const $ = (selector, root = document) => root.querySelector(selector);
const AGENT_KIND = { robot_tractor: "robot", manned_tractor: "tractor", charging_station: "charger" };
const vehicles = new Map();
let routes = [];
let fields = [];

// --- vehicles ---

// Rows are rebuilt only when vehicles come or go; otherwise their cells change
// in place, so an Edit button is never swapped out from under a finger.
let shownIds = "";

function renderVehicles() {
  const rows = [...vehicles.values()].sort((a, b) => a.name.localeCompare(b.name));
  const ids = rows.map((v) => v.id).join(",");
  if (ids !== shownIds) {
    shownIds = ids;
    $("#vehicles tbody").innerHTML = rows.length ? rows.map(vehicleRow).join("")
      : `<tr><td colspan="7" class="empty">${gettext("No vehicles yet.")}</td></tr>`;
  }
  for (const vehicle of rows) updateRow(vehicle);
}

function vehicleRow(vehicle) {
  const manage = config.can_manage ? `<td><div class="actions">
    <button type="button" class="small" data-edit="${vehicle.id}">${gettext("Edit")}</button>
    <button type="button" class="small" data-keys="${vehicle.id}">${gettext("Keys")}</button>
    <button type="button" class="small" data-delete-vehicle="${vehicle.id}">${gettext("Delete")}</button></div></td>` : "";
  return `<tr data-vehicle="${vehicle.id}"><td class="name"></td><td class="kind hide-phone"></td>
    <td class="state"></td><td class="battery"></td><td class="hide-phone seen"></td>
    <td class="hide-phone limit"></td>${manage}</tr>`;
}

function updateRow(vehicle) {
  const row = $(`#vehicles tr[data-vehicle="${vehicle.id}"]`);
  const status = statusOf(vehicle, config.offline_after);
  const cells = {
    name: `<strong>${escapeHtml(vehicle.name)}</strong>`,
    kind: escapeHtml(config.kinds[vehicle.kind] || words(vehicle.kind)),
    state: `<span class="chip status-${status}">${STATUS_WORDS[status]}</span> ${escapeHtml(words(vehicle.state))}`,
    // A station has no battery of its own: a dash, not "–" dressed as a figure.
    battery: vehicle.kind === "charging_station" ? "" : batteryText(vehicle.battery),
    seen: ago(vehicle.last_seen),
    limit: vehicle.max_speed_mps != null && vehicle.kind !== "charging_station" ? speed(vehicle.max_speed_mps) : "",
  };
  for (const [name, html] of Object.entries(cells)) {
    const cell = $(`td.${name}`, row);
    if (cell.innerHTML !== html) cell.innerHTML = html;
  }
}

async function loadVehicles() {
  for (const vehicle of await listAll(`/api/v1/vehicles/?farm=${farm}`)) {
    vehicles.set(vehicle.id, { ...vehicles.get(vehicle.id), ...vehicle });
  }
  renderVehicles();
  offerTrackVehicles();
}

function editVehicle(vehicle) {
  const dialog = $("#vehicle-dialog");
  const form = $("#vehicle-form");
  form.reset();
  form.dataset.vehicle = vehicle ? vehicle.id : "";
  $("#vehicle-dialog-title").textContent = vehicle ? say(gettext("Edit %(name)s"), { name: vehicle.name }) : gettext("Add vehicle");
  if (vehicle) {
    form.elements.name.value = vehicle.name;
    form.elements.kind.value = vehicle.kind;
    form.elements.max_speed_kmh.value = Math.round(vehicle.max_speed_mps * 36) / 10;
    form.elements.model.value = vehicle.model || "";
    form.elements.implement_name.value = vehicle.implement_name || "";
    form.elements.implement_width_m.value = vehicle.implement_width_m;
    form.elements.implement_offset_m.value = vehicle.implement_offset_m;
  }
  // A vehicle's kind decides its agent and its commands: it is chosen once.
  form.elements.kind.disabled = Boolean(vehicle);
  $(".result", form).innerHTML = "";
  dialog.showModal();
}

async function saveVehicle(form) {
  const id = form.dataset.vehicle;
  // Checked here in km/h, as the farmer typed it (the API's limit is in m/s).
  const kmh = Number(form.elements.max_speed_kmh.value);
  if (!(kmh > 0 && kmh <= config.max_speed_kmh)) {
    showResult(form, interpolate(gettext("The speed limit must be over 0 and at most %(max)s km/h."),
      { max: config.max_speed_kmh }, true));
    return;
  }
  const body = { name: form.elements.name.value.trim(), model: form.elements.model.value.trim(),
    max_speed_mps: Math.round((Number(form.elements.max_speed_kmh.value) / 3.6) * 1000) / 1000,
    implement_name: form.elements.implement_name.value.trim(),
    implement_width_m: Number(form.elements.implement_width_m.value),
    implement_offset_m: Number(form.elements.implement_offset_m.value) };
  if (!id) Object.assign(body, { farm: config.farm.slug, kind: form.elements.kind.value });
  try {
    const saved = await api(id ? `/api/v1/vehicles/${id}/` : "/api/v1/vehicles/",
      { method: id ? "PATCH" : "POST", body });
    vehicles.set(saved.id, { ...vehicles.get(saved.id), ...saved });
    renderVehicles();
    $("#vehicle-dialog").close();
  } catch (problem) {
    showResult(form, problem.message);
  }
}

// --- keys ---

async function showKeys(vehicle) {
  const dialog = $("#keys-dialog");
  dialog.dataset.vehicle = vehicle.id;
  $("#keys-dialog-title").textContent = say(gettext("Keys of %(name)s"), { name: vehicle.name });
  $(".new-key", dialog).innerHTML = "";
  $(".result", dialog).innerHTML = "";
  $("#key-form").reset();
  if (!dialog.open) dialog.showModal();
  await renderKeys(vehicle);
}

async function renderKeys(vehicle) {
  const list = $("#keys-dialog .keys-list");
  try {
    const keys = await api(`/api/v1/vehicles/${vehicle.id}/keys/`);
    list.innerHTML = keys.length ? `<table><thead><tr><th>${gettext("Key")}</th><th>${gettext("Label")}</th><th>${gettext("Last used")}</th><th></th></tr></thead><tbody>
      ${keys.map((key) => `<tr data-key="${key.id}" class="${key.revoked ? "revoked" : ""}">
        <td><code>${escapeHtml(key.prefix)}…</code></td><td>${escapeHtml(key.label)}</td>
        <td>${key.revoked ? gettext("revoked") : ago(key.last_used_at)}</td>
        <td>${key.revoked ? "" : `<button type="button" class="small" data-revoke="${key.id}">${gettext("Revoke")}</button>`}</td></tr>`).join("")}
      </tbody></table>` : `<p class="empty">${gettext("No keys yet: this vehicle cannot report.")}</p>`;
  } catch (problem) {
    list.innerHTML = `<div class="alert">${escapeHtml(problem.message)}</div>`;
  }
}

async function createKey(form) {
  const dialog = $("#keys-dialog");
  const vehicle = vehicles.get(Number(dialog.dataset.vehicle));
  try {
    const key = await api(`/api/v1/vehicles/${vehicle.id}/keys/`, { method: "POST",
      body: { label: form.elements.label.value.trim() } });
    const command = `python -m agents run --server ${location.origin} --key ${key.key} --kind ${AGENT_KIND[vehicle.kind]}`;
    $(".new-key", dialog).innerHTML = `<div class="key-secret">
      <p><strong>${gettext("Copy it now: this key is shown only this once.")}</strong></p>
      <div class="copy-row"><code class="secret">${escapeHtml(key.key)}</code>
        <button type="button" class="small" data-copy="secret">${gettext("Copy")}</button></div>
      <p>${gettext("On the vehicle's computer, start its agent with:")}</p>
      <div class="copy-row"><code class="command">${escapeHtml(command)}</code>
        <button type="button" class="small" data-copy="command">${gettext("Copy")}</button></div></div>`;
    form.reset();
    await renderKeys(vehicle);
  } catch (problem) {
    showResult(dialog, problem.message);
  }
}

async function revokeKey(keyId) {
  const dialog = $("#keys-dialog");
  const vehicle = vehicles.get(Number(dialog.dataset.vehicle));
  try {
    await api(`/api/v1/vehicles/${vehicle.id}/keys/${keyId}/revoke/`, { method: "POST" });
    await renderKeys(vehicle);
  } catch (problem) {
    showResult(dialog, problem.message);
  }
}

async function copy(button) {
  const text = $(`code.${button.dataset.copy}`, button.closest(".key-secret")).textContent;
  try {
    await navigator.clipboard.writeText(text);
    button.textContent = gettext("Copied");
  } catch {
    // No clipboard (plain http on a phone): select the text so a long press copies it.
    const range = document.createRange();
    range.selectNodeContents($(`code.${button.dataset.copy}`, button.closest(".key-secret")));
    getSelection().removeAllRanges();
    getSelection().addRange(range);
    button.textContent = gettext("Selected");
  }
}

// --- routes and fields ---

const preview = L.map("preview-map", { zoomSnap: 0.25 }).setView([config.farm.lat, config.farm.lon], config.zoom);
if (config.tiles[0]) L.tileLayer(config.tiles[0].url, config.tiles[0].options).addTo(preview);
const previewLayer = L.layerGroup().addTo(preview);
const fieldsLayer = L.layerGroup().addTo(preview);

function renderRoutes() {
  $("#routes tbody").innerHTML = routes.length ? routes.map((route) => `<tr data-route="${route.id}">
    <td><strong>${escapeHtml(route.name)}</strong></td><td class="hide-phone">${escapeHtml(words(route.purpose))}</td>
    <td>${route.waypoint_count}</td><td>${distance(route.length_m)}</td>
    <td><div class="actions"><button type="button" class="small" data-preview-route="${route.id}">${gettext("Preview")}</button>
    ${config.can_command ? `<button type="button" class="small" data-delete-route="${route.id}">${gettext("Delete")}</button>` : ""}</div></td></tr>`).join("")
    : `<tr><td colspan="5" class="empty">${gettext("No routes yet: upload a waypoint file.")}</td></tr>`;
}

function renderFields() {
  $("#fields tbody").innerHTML = fields.length ? fields.map((field) => `<tr data-field="${field.id}">
    <td><strong>${escapeHtml(field.name)}</strong></td><td>${area(field.area_ha)}</td>
    <td class="hide-phone">${number(field.headland_m, Number.isInteger(field.headland_m) ? 0 : 1)} m</td>
    <td class="hide-phone">${field.entry_lat != null ? gettext("entry") : "–"} / ${field.exit_lat != null ? gettext("exit") : "–"}</td>
    <td><div class="actions"><button type="button" class="small" data-preview-field="${field.id}">${gettext("Preview")}</button>
    ${config.can_command ? `<button type="button" class="small" data-plan-field="${field.id}">${gettext("Plan coverage")}</button>` : ""}
    ${config.can_command ? `<button type="button" class="small" data-delete-field="${field.id}">${gettext("Delete")}</button>` : ""}</div></td></tr>`).join("")
    : `<tr><td colspan="5" class="empty">${gettext("No fields yet: draw one on the map or upload a boundary.")}</td></tr>`;
  fieldsLayer.clearLayers();
  for (const field of fields) {
    L.geoJSON(field.boundary, { style: { color: "#2e7d32", weight: 1.5, fillOpacity: 0.1 } })
      .bindTooltip(escapeHtml(field.name)).addTo(fieldsLayer);
  }
}

function showOnPreview(layer) {
  previewLayer.clearLayers();
  layer.addTo(previewLayer);
  preview.fitBounds(layer.getBounds(), { padding: [20, 20], maxZoom: 18 });
  $("#preview-card").scrollIntoView({ behavior: "smooth", block: "nearest" });
}

function previewRoute(route) {
  const group = L.featureGroup([
    L.polyline(route.points, { color: "#6a1b9a", weight: 4, className: "route-preview" }),
    L.circleMarker(route.points[0], { radius: 6, color: "#fff", fillColor: "#1e8e3e", fillOpacity: 1 }),
    L.circleMarker(route.points.at(-1), { radius: 6, color: "#fff", fillColor: "#d93025", fillOpacity: 1 }),
  ]);
  showOnPreview(group);
}

function previewField(field) {
  const parts = [L.geoJSON(field.boundary, { style: { color: "#6a1b9a", weight: 3, fillOpacity: 0.2 } })];
  if (field.entry_lat != null) parts.push(L.circleMarker([field.entry_lat, field.entry_lon], { radius: 6, color: "#fff", fillColor: "#1e8e3e", fillOpacity: 1 }));
  if (field.exit_lat != null) parts.push(L.circleMarker([field.exit_lat, field.exit_lon], { radius: 6, color: "#fff", fillColor: "#d93025", fillOpacity: 1 }));
  showOnPreview(L.featureGroup(parts));
}

// --- a vehicle's day: its track on the preview map, and the files to take away ---

function offerTrackVehicles() {
  const select = $("#track-form").elements.vehicle;
  const drivers = [...vehicles.values()].filter((v) => v.kind !== "charging_station")
    .sort((a, b) => a.name.localeCompare(b.name));
  const ids = drivers.map((v) => v.id).join(",");
  if (select.dataset.ids === ids) return;
  select.dataset.ids = ids;
  select.replaceChildren(...drivers.map((v) => new Option(v.name, v.id)));
}

async function showTrack(form) {
  const vehicle = vehicles.get(Number(form.elements.vehicle.value));
  const day = form.elements.day.value;
  if (!vehicle || !day) return;
  const start = new Date(`${day}T00:00`);
  const end = new Date(start.getTime() + 24 * 3600_000);
  const range = `start=${encodeURIComponent(start.toISOString())}&end=${encodeURIComponent(end.toISOString())}`;
  const summary = $("#track-summary");
  try {
    const points = await api(`/api/v1/vehicles/${vehicle.id}/track/?${range}&max_points=3000`);
    $("#track-exports").hidden = !points.length;
    if (!points.length) {
      previewLayer.clearLayers();
      summary.textContent = say(gettext("%(name)s did not report on %(day)s."), { name: vehicle.name, day: date(start) });
      return;
    }
    const line = L.polyline(points.map((p) => [p.lat, p.lon]), { color: "#1565c0", weight: 3, className: "day-track" });
    const latlngs = line.getLatLngs();
    const metres = latlngs.slice(1).reduce((sum, p, i) => sum + latlngs[i].distanceTo(p), 0);
    showOnPreview(L.featureGroup([line]));
    summary.textContent = say(gettext("%(name)s on %(day)s: %(length)s between %(from)s and %(to)s."),
      { name: vehicle.name, day: date(start), length: distance(metres), from: clockOfDay(points[0].t), to: clockOfDay(points.at(-1).t) });
    for (const link of document.querySelectorAll("#track-exports a")) {
      link.href = `/api/v1/vehicles/${vehicle.id}/track/export?format=${link.dataset.format}&${range}`;
    }
  } catch (problem) {
    summary.textContent = problem.message;
  }
}

function confirmDelete(text, action) {
  const dialog = $("#confirm-dialog");
  $("#confirm-text").textContent = text;
  $(".result", dialog).innerHTML = "";
  $("[data-yes]", dialog).onclick = async () => {
    try {
      await action();
      dialog.close();
    } catch (problem) {
      showResult(dialog, problem.message);
    }
  };
  dialog.showModal();
}

async function loadRoutesAndFields() {
  [routes, fields] = await Promise.all([listAll(`/api/v1/routes/?farm=${farm}`),
    listAll(`/api/v1/fields/?farm=${farm}`)]);
  renderRoutes();
  renderFields();
  const all = L.featureGroup(fieldsLayer.getLayers());
  if (all.getLayers().length) preview.fitBounds(all.getBounds(), { padding: [20, 20] });
}

function toast(text) {
  const element = $("#toast");
  element.textContent = text;
  element.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { element.hidden = true; }, 5000);
}

function showResult(root, text) {
  $(".result", root).innerHTML = `<div class="alert" role="alert">${escapeHtml(text)}</div>`;
}

// --- wiring ---

document.addEventListener("click", (event) => {
  const target = event.target.closest("button");
  if (!target) return;
  const { edit, keys, revoke, previewRoute: routeId, previewField: fieldId, deleteRoute, deleteField,
    deleteVehicle, planField } = target.dataset;
  if (target.id === "add-vehicle") editVehicle(null);
  else if (edit) editVehicle(vehicles.get(Number(edit)));
  else if (keys) showKeys(vehicles.get(Number(keys)));
  else if (revoke) revokeKey(Number(revoke));
  else if (target.dataset.copy) copy(target);
  else if (routeId) previewRoute(routes.find((r) => r.id === Number(routeId)));
  else if (fieldId) previewField(fields.find((f) => f.id === Number(fieldId)));
  else if (deleteRoute) {
    const route = routes.find((r) => r.id === Number(deleteRoute));
    confirmDelete(say(gettext("Delete the route %(name)s? Tasks that used it keep their records."), { name: route.name }), async () => {
      await api(`/api/v1/routes/${route.id}/`, { method: "DELETE" });
      routes = routes.filter((r) => r.id !== route.id);
      previewLayer.clearLayers();
      renderRoutes();
    });
  } else if (planField) {
    planner.open(fields.find((f) => f.id === Number(planField)));
  } else if (deleteVehicle) {
    // Owners only (the Manage column): the farmer is told what goes with the vehicle.
    const vehicle = vehicles.get(Number(deleteVehicle));
    confirmDelete(say(gettext("Delete %(name)s? Its keys (its agent can no longer report), its recorded track, its camera picture, its events and its task history go with it. Routes and fields stay."), { name: vehicle.name }), async () => {
      await api(`/api/v1/vehicles/${vehicle.id}/`, { method: "DELETE" });
      vehicles.delete(vehicle.id);
      renderVehicles();
      toast(say(gettext("%(name)s is deleted."), { name: vehicle.name }));
    });
  } else if (deleteField) {
    const field = fields.find((f) => f.id === Number(deleteField));
    confirmDelete(say(gettext("Delete the field %(name)s?"), { name: field.name }), async () => {
      await api(`/api/v1/fields/${field.id}/`, { method: "DELETE" });
      fields = fields.filter((f) => f.id !== field.id);
      previewLayer.clearLayers();
      renderFields();
    });
  } else if (target.hasAttribute("data-close")) target.closest("dialog").close();
});

$("#vehicle-form").addEventListener("submit", (event) => {
  event.preventDefault();
  saveVehicle(event.target);
});
// A plan is timed at the speed of the farm's fastest robot (1.5 m/s with none).
const planner = new CoveragePlanner({
  card: $("#coverage-card"),
  showOnPreview,
  onSaved: (route) => {
    routes = [...routes, route];
    renderRoutes();
  },
  robotSpeed: () => {
    const speeds = [...vehicles.values()].filter((v) => v.kind === "robot_tractor" && v.max_speed_mps > 0)
      .map((v) => v.max_speed_mps);
    return speeds.length ? Math.max(...speeds) : 1.5;
  },
});

$("#track-form").elements.day.value = new Date().toLocaleDateString("sv"); // today, as YYYY-MM-DD
$("#track-form").addEventListener("submit", (event) => {
  event.preventDefault();
  showTrack(event.target);
});

$("#key-form").addEventListener("submit", (event) => {
  event.preventDefault();
  createKey(event.target);
});

$("#stop-all").addEventListener("click", async () => {
  try {
    const answer = await api(`/api/v1/farms/${farm}/stop-all`, { method: "POST" });
    toast(stopAllText(answer.stopped));
  } catch (problem) {
    toast(problem.message);
  }
});

const releaseAll = $("#release-all") && new ReleaseAll({
  button: $("#release-all"),
  box: $("#release-all-confirm"),
  farm: config.farm.slug,
  stopped: () => [...vehicles.values()].filter((v) => v.stop),
  toast,
});

new LiveLink(config.live_path, {
  onMessage(message) {
    clock.sync(message.server_time);
    if (message.type === "snapshot") for (const v of message.vehicles) vehicles.set(v.id, { ...vehicles.get(v.id), ...v });
    else if (message.type === "vehicle") vehicles.set(message.id, { ...vehicles.get(message.id), ...message });
    else return;
    renderVehicles();
    releaseAll?.refresh();
  },
  onState(state) {
    $("#link-dot").dataset.state = state.state;
    $("#link-banner").hidden = state.state !== "lost";
    if (state.state === "lost") $("#link-text").textContent = gettext("Connection lost: vehicle states are not live. Reconnecting…");
  },
}).start();

setInterval(renderVehicles, 1000);
loadVehicles();
showAlerts($("#alerts-form"), $("#alerts-address"), config.farm.slug).catch(() => {});
loadRoutesAndFields();
