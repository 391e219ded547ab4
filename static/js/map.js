// The map itself: base layers from settings, and the farm's fixed things
// (fence, fields with entry and exit, places). With no tiles at all (no network
// in the field) the map still works: everything on it is drawn by the page.

import { pointIcon, placeIcon } from "./icons.js";
import { distance } from "./format.js";
import { escapeHtml, words } from "./status.js";

const NO_TILES = gettext("No map pictures");
const LAYER_KEY = "fleet.baseLayer";

export function createMap(element, config) {
  const map = L.map(element, { zoomControl: true, zoomSnap: 0.25, zoomDelta: 0.5, maxZoom: 21 })
    .setView([config.farm.lat, config.farm.lon], config.zoom);
  // Field names sit under the vehicles: a label must never hide a robot.
  map.createPane("fieldLabels").style.zIndex = 450;
  addBaseLayers(map, config.tiles);
  L.control.scale({ imperial: false, position: "topleft" }).addTo(map);
  return map;
}

function addBaseLayers(map, tiles) {
  const layers = {};
  for (const tile of tiles) layers[tile.name] = L.tileLayer(tile.url, tile.options);
  layers[NO_TILES] = L.layerGroup();
  const remembered = localStorage.getItem(LAYER_KEY);
  const first = layers[remembered] ? remembered : (tiles[0] ? tiles[0].name : NO_TILES);
  layers[first].addTo(map);
  L.control.layers(layers, {}, { position: "topright" }).addTo(map);
  map.on("baselayerchange", (event) => localStorage.setItem(LAYER_KEY, event.name));
  for (const tile of tiles) warnWhenUnreachable(map, layers[tile.name]);
}

// A quiet note instead of a broken-looking map when tiles cannot be fetched.
function warnWhenUnreachable(map, layer) {
  let loaded = 0;
  let failed = 0;
  layer.on("tileload", () => { loaded += 1; note(map, false); });
  layer.on("tileerror", () => {
    failed += 1;
    if (loaded === 0 && failed >= 2) note(map, true);
  });
}

function note(map, show) {
  let element = map.getContainer().parentElement.querySelector(".notice");
  if (!element) {
    element = document.createElement("div");
    element.className = "notice";
    element.textContent = gettext("No map pictures (offline)");
    element.title = gettext("The map pictures cannot be fetched; fields and vehicles are still live.");
    map.getContainer().parentElement.append(element);
  }
  element.hidden = !show;
}

function placeCard(place) {
  const what = { charging_station: gettext("Charging station"), parking: gettext("Parking"),
    field_exit: gettext("Field exit"), depot: gettext("Depot") }[place.kind] || words(place.kind);
  const radius = interpolate(gettext("%(radius)s radius"), { radius: distance(place.radius_m) }, true);
  return `<strong>${escapeHtml(place.name)}</strong><br>${escapeHtml(what)} · ${escapeHtml(radius)}`;
}

export function drawFence(map, boundary) {
  if (!boundary) return null;
  return L.geoJSON(boundary, {
    style: { color: "#5f6b5f", weight: 2, dashArray: "6 6", fill: false },
    interactive: false,
  }).addTo(map);
}

export class FarmLayer {
  // `padding()` says how much of the map the open sheets cover, so a preview
  // is fitted into the part the farmer can still see. Places are spread apart
  // from vehicles on top of them (spread.js) and open a card when tapped.
  constructor(map, padding = () => ({ padding: [40, 40] }), spreader = null, onField = null) {
    this.map = map;
    this.onField = onField; // a tap on a field (the dashboard: change its corners and points)
    this.padding = padding;
    this.fields = L.layerGroup().addTo(map);
    this.places = L.layerGroup().addTo(map);
    this.preview = L.layerGroup().addTo(map);
    this.placeMarkers = [];
    this.pointMarkers = []; // { fieldId, marker }: a field's entry and exit
    this.spreader = spreader;
    spreader?.add(() => this.placeMarkers.map(({ marker, place }) => ({
      marker, face: marker.getElement()?.querySelector(".place"), order: -1, name: place.name,
    })));
  }

  showFields(fields, style = { color: "#2e7d32", weight: 2, fillColor: "#81c784", fillOpacity: 0.18 }) {
    this.fields.clearLayers();
    this.pointMarkers = [];
    for (const field of fields) {
      const shape = L.geoJSON(field.boundary, { style: { ...style, className: "field-shape" } });
      shape.bindTooltip(escapeHtml(field.name), { permanent: true, direction: "center",
        className: "field-label", pane: "fieldLabels" });
      if (this.onField) shape.on("click", () => this.onField(field));
      shape.addTo(this.fields);
      for (const which of ["entry", "exit"]) {
        if (field[`${which}_lat`] == null) continue;
        const title = which === "entry" ? gettext("%(field)s: entry") : gettext("%(field)s: exit");
        const marker = L.marker([field[`${which}_lat`], field[`${which}_lon`]], { icon: pointIcon(which),
          title: interpolate(title, { field: field.name }, true), zIndexOffset: -100 }).addTo(this.fields);
        this.pointMarkers.push({ fieldId: field.id, marker });
      }
    }
  }

  // A field's saved entry and exit out of sight while the farmer drags new ones
  // (`fieldId` null: all shown again), so only one IN and one OUT are on the map.
  hidePoints(fieldId) {
    for (const { fieldId: id, marker } of this.pointMarkers) {
      marker.setOpacity(id === fieldId ? 0 : 1);
    }
  }

  showPlaces(places) {
    this.places.clearLayers();
    this.placeMarkers = [];
    for (const place of places) {
      L.circle([place.lat, place.lon], { radius: place.radius_m, color: "#5f6b5f", weight: 1.5,
        dashArray: "4 4", fillOpacity: 0.08, interactive: false }).addTo(this.places);
      const marker = L.marker([place.lat, place.lon], { icon: placeIcon(place), title: place.name,
        zIndexOffset: -200 }).bindTooltip(escapeHtml(place.name), { direction: "top" })
        .bindPopup(placeCard(place), { className: "place-card" })
        .addTo(this.places);
      this.placeMarkers.push({ marker, place });
    }
    this.spreader?.soon();
  }

  // The view before a preview zoomed in, to go back to when the farmer is done.
  remember() {
    if (!this.before) this.before = { center: this.map.getCenter(), zoom: this.map.getZoom() };
  }

  // A route drawn before the farmer confirms sending a robot along it, fitted
  // into view with the robot (`also`, [lat, lon]) so both are in sight.
  previewRoute(route, also = null) {
    this.preview.clearLayers();
    this.remember();
    if (!route || !route.points.length) return;
    const line = L.polyline(route.points, { color: "#6a1b9a", weight: 4, dashArray: "8 6",
      className: "route-preview" }).addTo(this.preview);
    L.circleMarker(route.points[0], { radius: 7, color: "#fff", fillColor: "#1e8e3e",
      fillOpacity: 1, weight: 2 }).bindTooltip(gettext("Start")).addTo(this.preview);
    L.circleMarker(route.points.at(-1), { radius: 7, color: "#fff", fillColor: "#d93025",
      fillOpacity: 1, weight: 2 }).bindTooltip(gettext("End")).addTo(this.preview);
    this.fit(line.getBounds(), also);
  }

  highlightField(field, also = null) {
    this.preview.clearLayers();
    this.remember();
    if (!field) return;
    const shape = L.geoJSON(field.boundary, {
      style: { color: "#6a1b9a", weight: 4, fillOpacity: 0.1 },
    }).addTo(this.preview);
    this.fit(shape.getBounds(), also);
  }

  fit(bounds, also) {
    if (also) bounds.extend(also);
    this.map.fitBounds(bounds, { ...this.padding(), maxZoom: 18 });
  }

  clearPreview() {
    this.preview.clearLayers();
    if (this.before) this.map.setView(this.before.center, this.before.zoom);
    this.before = null;
  }
}
