// The upload page: pick a file, watch it go up (XMLHttpRequest reports upload
// progress, fetch does not), see it on the map as the server read it, then Save.
// The server does all the reading and checking; a refused file shows the place.

import { config, csrfToken } from "./api.js";
import { createMap } from "./map.js";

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
const preview = L.featureGroup().addTo(map);
if (settings.farm.boundary) {
  L.geoJSON(settings.farm.boundary, { style: { color: "#555", weight: 1, fill: false } }).addTo(map);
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
      else reject({ message: (data && (data.error || data.detail)) || `The server answered ${request.status}.`,
                    where: (data && data.where) || "" });
    });
    request.addEventListener("error", () => reject({
      message: "The server cannot be reached. Check the network and try again.", where: "" }));
    request.send(body);
  });
}

function showProgress(fraction) {
  progress.hidden = false;
  progress.value = fraction;
  statusLine.textContent = fraction < 1 ? `Uploading… ${Math.round(fraction * 100)} %` : "Reading the file…";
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
    ? `${answer.fields.length} fields, ${total.toFixed(2)} ha in all, read as ${answer.format}.`
    : `A field of ${total.toFixed(2)} ha, read as ${answer.format}.`;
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
  label.append(box, document.createTextNode(`${field.name} · ${field.area_ha.toFixed(2)} ha`));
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
    L.circleMarker(answer.points[0], { radius: 6, color: "#2e7d32" }).bindTooltip("Start").addTo(preview);
    L.circleMarker(answer.points[answer.points.length - 1], { radius: 6, color: "#b00020" })
      .bindTooltip("End").addTo(preview);
    statusLine.textContent =
      `${answer.waypoints} waypoints, ${Math.round(answer.length_m)} m, read as ${answer.format}.`;
  }
  if (preview.getLayers().length) map.fitBounds(preview.getBounds(), { padding: [20, 20] });
  showWarnings(answer.warnings);
}

async function previewFile(keepLine = false) {
  clear(keepLine);
  if (!fileInput.files.length) return;
  const size = [...fileInput.files].reduce((sum, file) => sum + file.size, 0);
  if (size > settings.max_bytes) {
    showError({ message: `The file is larger than ${(settings.max_bytes / 1e6).toFixed(1)} MB.`, where: "" });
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
      ? `Saved ${saved.length} fields: ${saved.map((field) => `“${field.name}”`).join(", ")}.`
      : `Saved as “${saved[0].name}”.`;
  } catch (problem) {
    showError(problem);
    saveButton.disabled = false;
  }
}

function showKindInputs() {
  for (const element of form.querySelectorAll(".for-route")) element.hidden = kind.value !== "route";
  for (const element of form.querySelectorAll(".for-field")) element.hidden = kind.value !== "field";
}

kind.addEventListener("change", () => { showKindInputs(); previewFile(); });
fileInput.addEventListener("change", () => previewFile());
lineSelect.addEventListener("change", () => previewFile(true));
saveButton.addEventListener("click", save);
showKindInputs();
