// Drawing a new field on the map: the boundary (a corner at a time, the last one
// undone with a tap), then where vehicles enter and leave it, then a name; or
// moving the corners, the entry and the exit of a saved field. Before either is
// saved the server says whether it crosses the farm's fence and which fields it
// overlaps, by how much: a warning the farmer reads, not a refusal. Saved through
// the farmer API, which refuses an entry or exit more than 20 m off the field.

import { api } from "./api.js";
import { area } from "./format.js";
import { pointIcon } from "./icons.js";
import { escapeHtml } from "./status.js";

const say = (text, values) => interpolate(text, values, true);
const WORTH_HA = 0.01; // 100 m²: less is a corner tapped a little off, not a crossing

// The server names the point it refuses (entry_lat ...) and says why in English;
// a point too far from the field is the one refusal the map can lead to.
function pointProblem(problem) {
  if (/^entry_/.test(problem.field || "")) {
    return gettext("The entry point is too far from the field. Put it in the field or at most 20 m from its edge.");
  }
  if (/^exit_/.test(problem.field || "")) {
    return gettext("The exit point is too far from the field. Put it in the field or at most 20 m from its edge.");
  }
  return problem.message;
}

export class FieldDrawing {
  constructor({ map, sheet, farm, onSaved, onEdit = null }) {
    this.map = map;
    this.onEdit = onEdit; // told the field being changed (null when done), to hide its saved points
    this.sheet = sheet;
    this.body = sheet.querySelector(".body");
    this.farm = farm;
    this.onSaved = onSaved;
    this.handler = null;
    this.editing = null; // the saved field being changed: its shape, markers and what moved
    this.placing = null; // "entry" or "exit" while the next tap on the map sets that point
    this.checks = sheet.querySelector(".checks");
    this.layers = L.layerGroup().addTo(map);
    sheet.querySelector("[data-close]").addEventListener("click", () => this.cancel());
    map.on(L.Draw.Event.CREATED, (event) => this.created(event));
  }

  start() {
    this.cancel();
    this.sheet.hidden = false;
    this.sheet.querySelector("h2").textContent = gettext("New field");
    this.shape = this.entry = this.exit = null;
    this.step("boundary");
  }

  step(name) {
    this.stepName = name;
    this.stopHandler();
    const texts = {
      boundary: gettext("Tap the corners of the field on the map, one after another. Tap the first corner again to finish."),
      entry: gettext("Tap where vehicles drive into the field."),
      exit: gettext("Tap where vehicles leave the field (towards the charging station)."),
    };
    if (name === "details") {
      this.details();
      return;
    }
    this.body.innerHTML = `<p data-step="${name}">${texts[name]}</p>
      <div class="form-actions">${name === "boundary" ? `<button type="button" data-undo>${gettext("Undo last corner")}</button>` : `<button type="button" data-skip>${gettext("Skip")}</button>`}
      <button type="button" data-cancel>${gettext("Cancel")}</button></div>`;
    this.body.querySelector("[data-cancel]").addEventListener("click", () => this.cancel());
    this.body.querySelector("[data-skip]")?.addEventListener("click", () => this.step(name === "entry" ? "exit" : "details"));
    this.body.querySelector("[data-undo]")?.addEventListener("click", () => this.handler?.deleteLastVertex());
    this.handler = name === "boundary"
      ? new L.Draw.Polygon(this.map, { allowIntersection: false, showArea: true, metric: true,
        shapeOptions: { color: "#6a1b9a", weight: 3 } })
      : new L.Draw.Marker(this.map, { icon: pointIcon(name) });
    this.handler.enable();
  }

  created(event) {
    if (this.sheet.hidden) return;
    this.layers.addLayer(event.layer);
    if (this.stepName === "boundary") {
      this.shape = event.layer;
      this.check(this.shape, null);
      this.step("entry");
    } else if (this.stepName === "entry") {
      this.entry = event.layer.getLatLng();
      this.step("exit");
    } else if (this.stepName === "exit") {
      this.exit = event.layer.getLatLng();
      this.step("details");
    }
  }

  details() {
    this.body.innerHTML = `<form novalidate>
      <label>${gettext("Name of the field")} <input name="name" required maxlength="100" autocomplete="off"></label>
      <label>${gettext("Headland width (m)")} <input name="headland_m" type="number" inputmode="decimal" value="12" step="1"></label>
      <p class="menu-note">${gettext("Entry")}: ${this.entry ? gettext("set") : gettext("none")} · ${gettext("Exit")}: ${this.exit ? gettext("set") : gettext("none")}</p>
      <div class="checks"></div>
      <div class="form-actions"><button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="submit" class="primary">${gettext("Save field")}</button></div><div class="result"></div></form>`;
    const form = this.body.querySelector("form");
    form.querySelector("[data-cancel]").addEventListener("click", () => this.cancel());
    form.addEventListener("submit", (event) => {
      event.preventDefault();
      this.save(form);
    });
    form.elements.name.focus();
  }

  async save(form) {
    const body = {
      farm: this.farm,
      name: form.elements.name.value.trim(),
      headland_m: Number(form.elements.headland_m.value),
      boundary: this.shape.toGeoJSON().geometry,
    };
    if (this.entry) Object.assign(body, { entry_lat: this.entry.lat, entry_lon: this.entry.lng });
    if (this.exit) Object.assign(body, { exit_lat: this.exit.lat, exit_lon: this.exit.lng });
    try {
      const field = await api("/api/v1/fields/", { method: "POST", body });
      this.cancel();
      this.onSaved(field);
    } catch (problem) {
      form.querySelector(".result").innerHTML = `<div class="alert" role="alert">${escapeHtml(pointProblem(problem))}</div>`;
    }
  }

  stopHandler() {
    if (this.handler) this.handler.disable();
    this.handler = null;
  }

  cancel() {
    this.stopHandler();
    if (this.editing) {
      this.map.off("click", this.tapped, this);
      this.placeNext(null);
      this.editing = null;
      this.onEdit?.(null);
    }
    this.layers.clearLayers();
    this.checks.replaceChildren();
    this.sheet.hidden = true;
  }

  // A saved field: drag a corner to move it, drag a middle handle to add one, tap one
  // to take it away; drag IN or OUT, or tap "Set entry" and then the map (easier on a
  // phone than finding a small marker under a finger), to move where vehicles drive
  // in and out. Only what was moved is saved; the corners are checked after every change.
  edit(field) {
    this.cancel();
    if (field.boundary.type !== "Polygon") return;
    this.sheet.hidden = false;
    this.sheet.querySelector("h2").textContent = say(gettext("Change %(name)s"), { name: field.name });
    const rings = field.boundary.coordinates.map((ring) => ring.slice(0, -1).map(([lon, lat]) => [lat, lon]));
    const shape = L.polygon(rings, { color: "#6a1b9a", weight: 3 }).addTo(this.layers);
    this.editing = { field, shape, cornersMoved: false, moved: {}, markers: {} };
    shape.editing.enable();
    shape.on("edit", () => {
      this.editing.cornersMoved = true;
      this.check(shape, field.id);
    });
    for (const which of ["entry", "exit"]) {
      if (field[`${which}_lat`] != null) this.putPoint(which, L.latLng(field[`${which}_lat`], field[`${which}_lon`]));
    }
    this.onEdit?.(field);
    this.map.on("click", this.tapped, this);
    this.body.innerHTML = `<p data-step="corners">${gettext("Drag a corner to move it, or a small square between two corners to add one. Tap a corner to take it away.")}</p>
      <p data-step="points">${say(gettext("Drag %(in)s and %(out)s to move where vehicles drive in and out, or tap a button here and then the map."), { in: gettext("IN"), out: gettext("OUT") })}</p>
      <div class="form-actions"><button type="button" data-set="entry" aria-pressed="false">${gettext("Set entry")}</button>
      <button type="button" data-set="exit" aria-pressed="false">${gettext("Set exit")}</button></div>
      <p class="menu-note" data-placing aria-live="polite"></p>
      <div class="form-actions"><button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="button" class="primary" data-save>${gettext("Save changes")}</button></div><div class="result"></div>`;
    this.body.querySelector("[data-cancel]").addEventListener("click", () => this.cancel());
    for (const button of this.body.querySelectorAll("[data-set]")) {
      button.addEventListener("click", () => this.placeNext(this.placing === button.dataset.set ? null : button.dataset.set));
    }
    this.body.querySelector("[data-save]").addEventListener("click", () => this.saveEdit());
    this.fitUncovered(shape.getBounds());
    this.check(shape, field.id);
  }

  // The field in the part of the map the sheet leaves free: below it on a phone's
  // bottom sheet, beside it on a wider screen, so the corners and points can be reached.
  fitUncovered(bounds) {
    const sheet = this.sheet;
    const around = window.innerWidth <= 700
      ? { paddingTopLeft: [30, 60], paddingBottomRight: [30, sheet.offsetHeight + 30] }
      : { paddingTopLeft: [sheet.offsetLeft + sheet.offsetWidth + 40, 60], paddingBottomRight: [60, 60] };
    const fit = () => this.map.fitBounds(bounds, { ...around, maxZoom: 18, animate: false });
    // Leaflet drops a new view asked for while it zooms (the first view of the farm
    // may still be zooming in): fit once that zoom has ended.
    if (this.map._animatingZoom) this.map.once("zoomend", fit);
    else fit();
  }

  // The entry or exit point being changed, as a marker the farmer can drag.
  putPoint(which, at) {
    const { markers, moved } = this.editing;
    if (markers[which]) {
      markers[which].setLatLng(at);
      return;
    }
    const marker = L.marker(at, { icon: pointIcon(which, "editing"), draggable: true, autoPan: true,
      title: which === "entry" ? gettext("Entry") : gettext("Exit"), zIndexOffset: 1000 }).addTo(this.layers);
    marker.on("dragend", () => { moved[which] = true; });
    markers[which] = marker;
  }

  // "Set entry" / "Set exit": the next tap on the map puts the point there.
  placeNext(which) {
    this.placing = which;
    for (const button of this.body.querySelectorAll("[data-set]")) {
      button.setAttribute("aria-pressed", String(button.dataset.set === which));
    }
    const texts = { entry: gettext("Tap where vehicles drive into the field."),
      exit: gettext("Tap where vehicles leave the field (towards the charging station).") };
    const note = this.body.querySelector("[data-placing]");
    if (note) note.textContent = which ? texts[which] : "";
    this.map.getContainer().classList.toggle("placing-point", Boolean(which));
  }

  tapped(event) {
    if (!this.placing || this.sheet.hidden) return;
    this.putPoint(this.placing, event.latlng);
    this.editing.moved[this.placing] = true;
    this.placeNext(null);
  }

  async saveEdit() {
    const { field, shape, cornersMoved, moved, markers } = this.editing;
    const body = cornersMoved ? { boundary: shape.toGeoJSON().geometry } : {};
    for (const which of ["entry", "exit"]) {
      if (!moved[which]) continue;
      const at = markers[which].getLatLng();
      Object.assign(body, { [`${which}_lat`]: at.lat, [`${which}_lon`]: at.lng });
    }
    try {
      const saved = await api(`/api/v1/fields/${field.id}/`, { method: "PATCH", body });
      this.cancel();
      this.onSaved(saved);
    } catch (problem) {
      this.body.querySelector(".result").innerHTML = `<div class="alert" role="alert">${escapeHtml(pointProblem(problem))}</div>`;
    }
  }

  // What the server says of these corners, shown above the steps until the sheet closes.
  async check(shape, fieldId) {
    let answer;
    try {
      answer = await api("/api/v1/fields/check/", { method: "POST",
        body: { farm: this.farm, boundary: shape.toGeoJSON().geometry, field: fieldId } });
    } catch {
      return; // the check only warns: without it the farmer can still save
    }
    const warnings = [];
    if (answer.outside_fence_ha != null && answer.outside_fence_ha >= WORTH_HA) {
      warnings.push(say(gettext("%(area)s of it lies outside the farm's fence, where robots may not drive."),
        { area: area(answer.outside_fence_ha) }));
    }
    for (const other of answer.overlaps) {
      warnings.push(say(gettext("It overlaps %(name)s by %(area)s: a robot sent to one may drive onto the other."),
        { name: other.name, area: area(other.area_ha) }));
    }
    this.checks.innerHTML = warnings.map((text) => `<p class="warning" role="alert">${escapeHtml(text)}</p>`).join("");
  }
}
