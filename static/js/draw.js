// Drawing a new field on the map: the boundary, then where vehicles enter and
// leave it, then a name. Saved through the farmer API like any other field.

import { api } from "./api.js";
import { pointIcon } from "./icons.js";
import { escapeHtml } from "./status.js";

export class FieldDrawing {
  constructor({ map, sheet, farm, onSaved }) {
    this.map = map;
    this.sheet = sheet;
    this.body = sheet.querySelector(".body");
    this.farm = farm;
    this.onSaved = onSaved;
    this.handler = null;
    this.layers = L.layerGroup().addTo(map);
    sheet.querySelector("[data-close]").addEventListener("click", () => this.cancel());
    map.on(L.Draw.Event.CREATED, (event) => this.created(event));
  }

  start() {
    this.cancel();
    this.sheet.hidden = false;
    this.shape = this.entry = this.exit = null;
    this.step("boundary");
  }

  step(name) {
    this.stepName = name;
    this.stopHandler();
    const texts = {
      boundary: "Tap the corners of the field on the map, one after another. Tap the first corner again to finish.",
      entry: "Tap where vehicles drive into the field.",
      exit: "Tap where vehicles leave the field (towards the charging station).",
    };
    if (name === "details") {
      this.details();
      return;
    }
    this.body.innerHTML = `<p data-step="${name}">${texts[name]}</p>
      <div class="form-actions">${name === "boundary" ? "" : `<button type="button" data-skip>Skip</button>`}
      <button type="button" data-cancel>Cancel</button></div>`;
    this.body.querySelector("[data-cancel]").addEventListener("click", () => this.cancel());
    this.body.querySelector("[data-skip]")?.addEventListener("click", () => this.step(name === "entry" ? "exit" : "details"));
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
      <label>Name of the field <input name="name" required maxlength="100" autocomplete="off"></label>
      <label>Headland width (m) <input name="headland_m" type="number" inputmode="decimal" value="12" step="1"></label>
      <p class="menu-note">Entry: ${this.entry ? "set" : "none"} · Exit: ${this.exit ? "set" : "none"}</p>
      <div class="form-actions"><button type="button" data-cancel>Cancel</button>
      <button type="submit" class="primary">Save field</button></div><div class="result"></div></form>`;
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
    this.sheet.hidden = true;
  }
}
