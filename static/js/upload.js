// The upload page: pick a file, watch it go up (XMLHttpRequest reports upload
// progress, fetch does not), see it on the map as the server read it, then Save.
// The server does all the reading and checking; a refused file shows the place.

import { api, config, csrfToken, listAll } from "./api.js";
import { area, distance, number, percent } from "./format.js";
import { describe } from "./forms.js";
import { createMap, FarmLayer } from "./map.js";
import { escapeHtml } from "./status.js";

const say = (text, values) => interpolate(text, values, true);

const settings = config();
const form = document.getElementById("upload-form");
const kind = document.getElementById("upload-kind");
const fileInput = document.getElementById("upload-file");
const progress = document.getElementById("upload-progress");
const statusLine = document.getElementById("upload-status");
const errorLine = document.getElementById("upload-error");
const warningList = document.getElementById("upload-warnings");
const saveButton = document.getElementById("upload-save");
const fieldBox = document.getElementById("upload-fields");
const fieldList = document.getElementById("upload-field-list");
const lineLabel = document.getElementById("upload-line-label");
const lineSelect = document.getElementById("upload-line");
const nameInput = document.getElementById("upload-name");

const map = createMap(document.getElementById("upload-map"), settings);
// The farm under the preview: its fence, fields and vehicles, so a file is judged where it lies.
const farmLayer = new FarmLayer(map);
const vehicleLayer = L.layerGroup().addTo(map);
const preview = L.featureGroup().addTo(map);
if (settings.farm.boundary) {
  L.geoJSON(settings.farm.boundary, { style: { color: "#555", weight: 1, fill: false } }).addTo(map);
}
let robots = [];
let stations = [];
let fields = [];

async function loadFarm() {
  const farm = encodeURIComponent(settings.farm.slug);
  try {
    const vehicles = await listAll(`/api/v1/vehicles/?farm=${farm}`);
    fields = await listAll(`/api/v1/fields/?farm=${farm}`);
    // Quieter than the file's own shapes drawn over them.
    farmLayer.showFields(fields, { color: "#5f6b5f", weight: 1.5, dashArray: "5 5", fillOpacity: 0.06 });
    vehicleLayer.clearLayers();
    for (const vehicle of vehicles.filter((v) => v.lat != null)) {
      L.circleMarker([vehicle.lat, vehicle.lon], { radius: 7, color: "#fff", weight: 2, fillColor: "#1a73e8",
        fillOpacity: 1, className: "upload-vehicle" }).bindTooltip(vehicle.name, { permanent: true, direction: "right" })
        .addTo(vehicleLayer);
    }
    // The whole farm in view until a file is previewed (that fits itself).
    const whole = L.featureGroup([...farmLayer.fields.getLayers(), ...vehicleLayer.getLayers()]);
    if (!preview.getLayers().length && whole.getLayers().length) {
      map.fitBounds(whole.getBounds(), { padding: [30, 30], maxZoom: 17 });
    }
    robots = vehicles.filter((v) => v.kind === "robot_tractor");
    stations = vehicles.filter((v) => v.kind === "charging_station");
  } catch (problem) {
    console.warn("upload: the farm's fields and vehicles could not be drawn", problem);
    // The preview works without them: the farm's things are only the background.
  }
}

// After a route is saved: pick a robot and send it along, with the map menu's own question.
function offerRobot(route) {
  const box = document.getElementById("upload-send");
  const picker = document.getElementById("upload-robot");
  if (!settings.can_command || !robots.length) return;
  picker.replaceChildren(...robots.map((robot) => new Option(robot.name, robot.id)));
  box.hidden = false;
  document.getElementById("upload-send-button").onclick = () => {
    const robot = robots.find((r) => String(r.id) === picker.value);
    const store = { routes: [route], fields, vehicles: new Map([...robots, ...stations].map((v) => [v.id, v])) };
    const question = describe(store, robot, "follow_waypoints", { route_id: route.id });
    const confirm = document.getElementById("upload-confirm");
    confirm.hidden = false;
    confirm.innerHTML = `<p>${escapeHtml(question)}</p><div class="form-actions">
      <button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="button" class="primary" data-confirm>${gettext("Confirm")}</button></div>`;
    confirm.querySelector("[data-cancel]").onclick = () => { confirm.hidden = true; };
    confirm.querySelector("[data-confirm]").onclick = () => sendRobot(robot, route);
  };
}

async function sendRobot(robot, route, wait = false) {
  const result = document.getElementById("upload-send-result");
  document.getElementById("upload-confirm").hidden = true;
  const body = { vehicle: robot.id, kind: "follow_waypoints", params: { route_id: route.id } };
  if (wait) body.when_offline = "wait";
  try {
    await api("/api/v1/tasks/", { method: "POST", body });
    result.innerHTML = `<div class="ok" role="status">${escapeHtml(say(gettext("Sent: %(command)s. Follow it in the task list."), { command: gettext("Follow waypoints") }))}
      <a href="/farms/${encodeURIComponent(settings.farm.slug)}/">${gettext("Map")}</a></div>`;
  } catch (problem) {
    result.innerHTML = `<div class="alert" role="alert">${escapeHtml(problem.message)}</div>`;
    // Offline: as in the map's menu, the farmer may let the command wait for it.
    if (problem.field === "when_offline") {
      const retry = document.createElement("button");
      retry.type = "button";
      retry.className = "small";
      retry.textContent = gettext("Send and wait");
      retry.addEventListener("click", () => sendRobot(robot, route, true));
      result.querySelector(".alert").append(" ", retry);
    }
  }
}


function endpoint() {
  const what = kind.value === "field" ? "fields" : "routes";
  return `/api/v1/farms/${encodeURIComponent(settings.farm.slug)}/${what}/upload`;
}

// Every picked file goes up: ISOXML keeps records in files beside TASKDATA.XML.
function formData(previewOnly) {
  const data = new FormData();
  for (const file of fileInput.files) data.append("file", file);
  const fields = kind.value === "field" ? ["name", "headland_m"] : ["name", "purpose", "field"];
  for (const name of fields) {
    const value = form.elements[name].value.trim();
    if (value && !form.elements[name].disabled) data.append(name, value);
  }
  if (kind.value === "route" && !lineLabel.hidden) data.append("feature", lineSelect.value);
  if (kind.value === "field" && !previewOnly) {
    for (const name of tickedFields()) data.append("feature", name);
  }
  if (previewOnly) data.append("preview", "1");
  return data;
}

function tickedFields() {
  return [...fieldList.querySelectorAll("input:checked")].map((box) => box.value);
}

// Resolves with the answer's JSON, or rejects with {message, where}.
function send(body) {
  return new Promise((resolve, reject) => {
    const request = new XMLHttpRequest();
    request.open("POST", endpoint());
    request.setRequestHeader("X-CSRFToken", csrfToken());
    request.setRequestHeader("Accept", "application/json");
    request.upload.addEventListener("progress", (event) => {
      if (event.lengthComputable) showProgress(event.loaded / event.total);
    });
    request.addEventListener("load", () => {
      let data = null;
      try { data = JSON.parse(request.responseText); } catch { /* not JSON */ }
      if (request.status >= 200 && request.status < 300) resolve(data);
      else reject({ message: (data && (data.error || data.detail)) || say(gettext("The server answered %(status)s."), { status: request.status }),
                    where: (data && data.where) || "" });
    });
    request.addEventListener("error", () => reject({
      message: gettext("The server cannot be reached. Check the network and try again."), where: "" }));
    request.send(body);
  });
}

function showProgress(fraction) {
  progress.hidden = false;
  progress.value = fraction;
  statusLine.textContent = fraction < 1 ? say(gettext("Uploading… %(percent)s"), { percent: percent(fraction * 100) }) : gettext("Reading the file…");
}

function showError(problem) {
  errorLine.hidden = false;
  errorLine.replaceChildren();
  if (problem.where) {
    const where = document.createElement("span");
    where.className = "upload-where";
    where.textContent = `${problem.where}: `;
    errorLine.append(where);
  }
  errorLine.append(document.createTextNode(problem.message));
}

function showWarnings(warnings) {
  warningList.replaceChildren(...warnings.map((text) => {
    const item = document.createElement("li");
    item.textContent = text;
    return item;
  }));
}

function clear(keepLine = false) {
  errorLine.hidden = true;
  warningList.replaceChildren();
  fieldList.replaceChildren();
  fieldBox.hidden = true;
  nameInput.disabled = false;
  if (!keepLine) lineLabel.hidden = true;
  preview.clearLayers();
  saveButton.disabled = true;
  statusLine.textContent = "";
  document.getElementById("upload-send").hidden = true;
}

// One layer and one tick box a field; an unticked field fades on the map.
function drawFields(answer) {
  const several = answer.fields.length > 1;
  fieldBox.hidden = !several;
  nameInput.disabled = several;  // a name names one field; a file of several has its own
  const total = answer.fields.reduce((sum, field) => sum + field.area_ha, 0);
  for (const field of answer.fields) {
    const layer = L.geoJSON(field.boundary, { style: { color: "#2e7d32", weight: 2 } })
      .bindTooltip(field.name, { permanent: several }).addTo(preview);
    if (several) fieldList.append(fieldItem(field, layer, answer.warnings));
  }
  statusLine.textContent = several
    ? say(gettext("%(count)s fields, %(area)s in all, read as %(format)s."), { count: answer.fields.length, area: area(total), format: answer.format })
    : say(gettext("A field of %(area)s, read as %(format)s."), { area: area(total), format: answer.format });
}

// The file's own warnings are listed once above; each field shows only its own.
function fieldItem(field, layer, fileWarnings) {
  const item = document.createElement("li");
  const label = document.createElement("label");
  const box = document.createElement("input");
  box.type = "checkbox";
  box.checked = true;
  box.value = field.name;
  box.addEventListener("change", () => {
    layer.setStyle({ opacity: box.checked ? 1 : 0.25, fillOpacity: box.checked ? 0.2 : 0.03 });
    saveButton.disabled = !settings.can_upload || !tickedFields().length;
  });
  label.append(box, document.createTextNode(`${field.name} · ${area(field.area_ha)}`));
  item.append(label);
  for (const text of field.warnings.filter((w) => !fileWarnings.includes(w))) {
    const note = document.createElement("small");
    note.textContent = text;
    item.append(document.createElement("br"), note);
  }
  return item;
}

function showLines(answer) {
  if (answer.lines.length < 2) return;
  const chosen = lineLabel.hidden ? answer.lines[0] : lineSelect.value;
  lineSelect.replaceChildren(...answer.lines.map((name) => new Option(name, name, false, name === chosen)));
  lineLabel.hidden = false;
}

function draw(answer) {
  preview.clearLayers();
  if (answer.fields) {
    drawFields(answer);
  } else {
    showLines(answer);
    L.polyline(answer.points, { color: "#1565c0", weight: 3 }).addTo(preview);
    L.circleMarker(answer.points[0], { radius: 6, color: "#2e7d32" }).bindTooltip(gettext("Start")).addTo(preview);
    L.circleMarker(answer.points[answer.points.length - 1], { radius: 6, color: "#b00020" })
      .bindTooltip(gettext("End")).addTo(preview);
    statusLine.textContent = say(gettext("%(count)s waypoints, %(length)s, read as %(format)s."),
      { count: answer.waypoints, length: distance(answer.length_m), format: answer.format });
  }
  if (preview.getLayers().length) map.fitBounds(preview.getBounds(), { padding: [20, 20] });
  showWarnings(answer.warnings);
}

async function previewFile(keepLine = false) {
  clear(keepLine);
  if (!fileInput.files.length) return;
  const size = [...fileInput.files].reduce((sum, file) => sum + file.size, 0);
  if (size > settings.max_bytes) {
    showError({ message: say(gettext("The file is larger than %(size)s MB."), { size: number(settings.max_bytes / 1e6, 1) }), where: "" });
    return;
  }
  try {
    draw(await send(formData(true)));
    saveButton.disabled = !settings.can_upload;
  } catch (problem) {
    progress.hidden = true;
    statusLine.textContent = "";
    showError(problem);
  }
}

async function save() {
  saveButton.disabled = true;
  try {
    const answer = await send(formData(false));
    const saved = answer.route ? [answer.route] : answer.fields.map((field) => field.field);
    statusLine.textContent = saved.length > 1
      ? say(gettext("Saved %(count)s fields: %(names)s."), { count: saved.length, names: saved.map((field) => `“${field.name}”`).join(", ") })
      : say(gettext("Saved as “%(name)s”."), { name: saved[0].name });
    if (answer.route) offerRobot(answer.route);
    else loadFarm();
  } catch (problem) {
    showError(problem);
    saveButton.disabled = false;
  }
}

function showKindInputs() {
  for (const element of form.querySelectorAll(".for-route")) element.hidden = kind.value !== "route";
  for (const element of form.querySelectorAll(".for-field")) element.hidden = kind.value !== "field";
}

kind.addEventListener("change", () => { showKindInputs();
loadFarm(); previewFile(); });
fileInput.addEventListener("change", () => previewFile());
lineSelect.addEventListener("change", () => previewFile(true));
saveButton.addEventListener("click", save);
showKindInputs();
loadFarm();
