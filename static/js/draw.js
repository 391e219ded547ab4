// Drawing a new field on the map: the boundary (a corner at a time, the last one
// undone with a tap), then where vehicles enter and leave it, then a name; or
// moving the corners of a saved field. Before either is saved the server says
// whether it crosses the farm's fence and which fields it overlaps, by how much:
// a warning the farmer reads, not a refusal. Saved through the farmer API.

import { api } from "./api.js";
import { area } from "./format.js";
import { pointIcon } from "./icons.js";
import { escapeHtml } from "./status.js";

const say = (text, values) => interpolate(text, values, true);
const WORTH_HA = 0.01; // 100 m²: less is a corner tapped a little off, not a crossing

export class FieldDrawing {
  constructor({ map, sheet, farm, onSaved }) {
    this.map = map;
    this.sheet = sheet;
    this.body = sheet.querySelector(".body");
    this.farm = farm;
    this.onSaved = onSaved;
    this.handler = null;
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
      form.querySelector(".result").innerHTML = `<div class="alert" role="alert">${escapeHtml(problem.message)}</div>`;
    }
  }

  stopHandler() {
    if (this.handler) this.handler.disable();
    this.handler = null;
  }

  cancel() {
    this.stopHandler();
    this.layers.clearLayers();
    this.checks.replaceChildren();
    this.sheet.hidden = true;
  }

  // A saved field's corners: drag one to move it, drag a middle handle to add one,
  // tap one to take it away; checked again after every change.
  edit(field) {
    this.cancel();
    if (field.boundary.type !== "Polygon") return;
    this.sheet.hidden = false;
    this.sheet.querySelector("h2").textContent = say(gettext("Corners of %(name)s"), { name: field.name });
    const rings = field.boundary.coordinates.map((ring) => ring.slice(0, -1).map(([lon, lat]) => [lat, lon]));
    const shape = L.polygon(rings, { color: "#6a1b9a", weight: 3 }).addTo(this.layers);
    shape.editing.enable();
    shape.on("edit", () => this.check(shape, field.id));
    this.map.fitBounds(shape.getBounds(), { padding: [60, 60], maxZoom: 18 });
    this.body.innerHTML = `<p data-step="corners">${gettext("Drag a corner to move it, or a small square between two corners to add one. Tap a corner to take it away.")}</p>
      <div class="form-actions"><button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="button" class="primary" data-save>${gettext("Save corners")}</button></div><div class="result"></div>`;
    this.body.querySelector("[data-cancel]").addEventListener("click", () => this.cancel());
    this.body.querySelector("[data-save]").addEventListener("click", async () => {
      try {
        const saved = await api(`/api/v1/fields/${field.id}/`, { method: "PATCH",
          body: { boundary: shape.toGeoJSON().geometry } });
        this.cancel();
        this.onSaved(saved);
      } catch (problem) {
        this.body.querySelector(".result").innerHTML = `<div class="alert" role="alert">${escapeHtml(problem.message)}</div>`;
      }
    });
    this.check(shape, field.id);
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
