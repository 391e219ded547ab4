// The farm dashboard: the live map, the vehicle bar and menus, the task and
// events panels, drawing fields, Stop all and Release all. Everything arrives
// on the live link; the farm's fixed things (fields, places, routes) come from
// the farmer API.

import { aheadText, RouteAhead } from "./ahead.js";
import { api, config as readConfig, listAll } from "./api.js";
import { FieldDrawing } from "./draw.js";
import { EVENT_WORDS, severity } from "./events.js";
import { area } from "./format.js";
import { LiveLink } from "./live.js";
import { createMap, drawFence, FarmLayer } from "./map.js";
import { VehicleMenu } from "./menu.js";
import { EventPanel, TaskPanel } from "./panels.js";
import { ReleaseAll } from "./release_all.js";
import { Spreader } from "./spread.js";
import { SwathLayer } from "./swaths.js";
import { eventText } from "./said.js";
import { clock, escapeHtml, STATUS_WORDS, statusOf, words } from "./status.js";
import { isOpen } from "./tasks.js";
import { stopAllText } from "./topbar.js";
import { VehicleLayer } from "./vehicles.js";

const TRAIL_PREFILL_MS = 5 * 60_000;

const config = readConfig();
const $ = (id) => document.getElementById(id);

class Store {
  constructor() {
    this.vehicles = new Map();
    this.tasks = new Map();
    this.events = new Map();
    this.fields = [];
    this.places = [];
    this.routes = [];
    this.listeners = [];
  }

  changed(what) {
    for (const listener of this.listeners) listener(what);
  }

  upsertTask(task) {
    this.tasks.set(task.id, { ...this.tasks.get(task.id), ...task });
    this.changed("tasks");
  }

  upsertEvent(event) {
    this.events.set(event.id, event);
    this.changed("events");
  }
}

const store = new Store();
const map = createMap($("map"), config);
drawFence(map, config.farm.boundary);
const spreader = new Spreader(map);
let drawing = null;
const farmLayer = new FarmLayer(map, uncoveredPadding, spreader, (field) => {
  // While "Set entry" waits for its tap, a tap on a field is that tap, not another field.
  if (!drawing || drawing.placing) return;
  closeSheets();
  drawing.edit(field);
});
// What the implements worked today, growing as they work (tasks/work).
new SwathLayer(map, { farm: config.farm.slug, day: config.today }).start();
const vehicles = new VehicleLayer(map, config.offline_after, (id) => selectVehicle(id), spreader);
const routeAhead = new RouteAhead(map, store);
// What is left of a running route, for the menu and the Tasks panel ("" when none).
store.leftOf = (task) => aheadText(routeAhead.ahead(task));
const menu = new VehicleMenu({ sheet: $("vehicle-sheet"), store, farmLayer, config,
  onClose: () => {
    vehicles.select(null);
    renderVehicleBar();
  } });
const tasksPanel = new TaskPanel($("tasks-panel"), store, config, toast);
const eventsPanel = new EventPanel($("events-panel"), store, config, toast);
const releaseAll = new ReleaseAll({ button: $("release-all"), box: $("release-all-confirm"),
  farm: config.farm.slug, stopped: () => [...store.vehicles.values()].filter((v) => v.stop), toast });
let firstSnapshot = true;
let linkState = { state: "connecting" };

function selectVehicle(id) {
  closeSheets();
  vehicles.select(id);
  menu.open(id);
  renderVehicleBar();
  keepInSight({ bringBack: true });
}

// The open menu must never cover the vehicle it commands: below it on a phone,
// beside it on a tablet or desk. When it would, or the vehicle is off screen
// (opened from the vehicle bar), the map pans it into the part left free.
// Not while a route or field preview is shown: that fits itself into the free part.
function keepInSight({ bringBack = false } = {}) {
  const sheet = $("vehicle-sheet");
  const face = vehicles.element(menu.vehicleId);
  // Never while the farmer drags the map: it would snap back under his finger.
  if (sheet.hidden || !face || farmLayer.before || map.dragging?.moving()) return;
  const area = map.getContainer().getBoundingClientRect();
  const cover = sheet.getBoundingClientRect();
  const seen = face.getBoundingClientRect();
  const label = face.querySelector(".vehicle-label")?.getBoundingClientRect() || seen;
  const box = { left: Math.min(seen.left, label.left), right: Math.max(seen.right, label.right),
    top: seen.top, bottom: Math.max(seen.bottom, label.bottom) };
  const gap = 12;
  const covered = box.right > cover.left - gap && box.left < cover.right + gap
    && box.bottom > cover.top - gap && box.top < cover.bottom + gap;
  const outside = bringBack && (box.right < area.left || box.left > area.right
    || box.bottom < area.top || box.top > area.bottom);
  if (!covered && !outside) return;
  const phone = cover.width >= area.width - 1;
  const free = phone
    ? { left: area.left, right: area.right, top: area.top + 56, bottom: cover.top }
    : { left: cover.right, right: area.right, top: area.top, bottom: area.bottom };
  const x = (box.left + box.right) / 2 - (free.left + free.right) / 2;
  const y = (box.top + box.bottom) / 2 - (free.top + free.bottom) / 2;
  map.panBy([x, y], { animate: false });
}
new ResizeObserver(() => keepInSight()).observe($("vehicle-sheet"));

// One chip per vehicle, coloured by status: any vehicle's menu in one tap, whatever
// the zoom and wherever it is (the chip opens the menu and brings it into sight).
function renderVehicleBar() {
  const bar = $("vehicle-bar");
  const list = [...store.vehicles.values()].sort((a, b) => a.name.localeCompare(b.name));
  const ids = list.map((v) => v.id).join(",");
  if (bar.dataset.ids !== ids) {
    bar.dataset.ids = ids;
    bar.innerHTML = list.map((v) => `<button type="button" class="vehicle-chip" data-vehicle-chip="${v.id}">
      <span class="dot" aria-hidden="true"></span><span class="chip-name">${escapeHtml(v.name)}</span></button>`).join("");
  }
  for (const vehicle of list) {
    const chip = bar.querySelector(`[data-vehicle-chip="${vehicle.id}"]`);
    const status = statusOf(vehicle, config.offline_after);
    chip.className = `vehicle-chip status-${status}${menu.vehicleId === vehicle.id ? " selected" : ""}`;
    chip.dataset.status = status;
    chip.setAttribute("aria-label", `${vehicle.name}: ${STATUS_WORDS[status]}${vehicle.stop ? `, ${gettext("stopped")}` : ""}`);
  }
}

$("vehicle-bar").addEventListener("click", (event) => {
  const chip = event.target.closest("[data-vehicle-chip]");
  if (chip) selectVehicle(Number(chip.dataset.vehicleChip));
});

function closeSheets() {
  $("side-panel").hidden = true;
  if (drawing) drawing.cancel(); // its shapes and markers go with the sheet
  else $("draw-sheet").hidden = true;
  if (!$("vehicle-sheet").hidden) menu.close();
}

store.listeners.push((what) => {
  if (what === "tasks" || what === "vehicles") {
    routeAhead.refresh();
    tasksPanel.render();
  }
  if (what === "vehicles") {
    renderVehicleBar();
    releaseAll.refresh();
  }
  if (what === "events") eventsPanel.render();
  $("task-count").textContent = [...store.tasks.values()].filter(isOpen).length || "";
  $("event-count").textContent = [...store.events.values()].filter((e) => !e.acknowledged).length || "";
  menu.refresh();
});

// The part of the map the vehicle menu leaves free: beside it on a desk, above it on a
// phone, with room for a vehicle's symbol and name at the edge (and the vehicle bar).
function uncoveredPadding() {
  const sheet = $("vehicle-sheet");
  if (sheet.hidden) return { padding: [40, 40] };
  if (window.innerWidth <= 700) {
    return { paddingTopLeft: [60, 80], paddingBottomRight: [60, sheet.offsetHeight + 50] };
  }
  return { paddingTopLeft: [sheet.offsetLeft + sheet.offsetWidth + 70, 80],
    paddingBottomRight: [70, 60] };
}

// --- live messages ---

const handlers = {
  snapshot(message) {
    clock.sync(message.server_time);
    if (message.offline_after) vehicles.offlineAfter = config.offline_after = message.offline_after;
    store.vehicles = new Map(message.vehicles.map((v) => [v.id, v]));
    for (const vehicle of message.vehicles) vehicles.upsert(vehicle);
    // After a reconnect the snapshot is the truth: what we missed is in it.
    store.tasks = new Map(message.tasks.map((t) => [t.id, t]));
    store.events = new Map(message.events.map((e) => [e.id, e]));
    store.changed("vehicles");
    store.changed("tasks");
    store.changed("events");
    if (firstSnapshot) {
      firstSnapshot = false;
      fitFarm(message.vehicles);
      prefillTrails(message.vehicles);
    }
  },
  vehicle(message) {
    clock.sync(message.server_time);
    // A message queued while the snapshot was read can be older than it: keep the newer.
    const known = store.vehicles.get(message.id);
    if (known && known.last_seen && message.last_seen && message.last_seen < known.last_seen) return;
    store.vehicles.set(message.id, message);
    vehicles.upsert(message);
    store.changed("vehicles");
    if (message.id === menu.vehicleId) keepInSight();
  },
  task(message) {
    store.upsertTask(message);
  },
  event(message) {
    const known = store.events.has(message.id);
    store.upsertEvent(message);
    // The open menu already says what its vehicle refused: one red message, not two.
    const told = message.kind === "task_failed" && message.vehicle === menu.vehicleId;
    // Only warnings and danger pop up, never a success.
    if (!known && !message.acknowledged && severity(message) !== "info" && !told) {
      const vehicle = store.vehicles.get(message.vehicle);
      toast(`${EVENT_WORDS[message.kind] || words(message.kind)}${vehicle ? `: ${vehicle.name}` : ""}. ${eventText(message)}`, true);
    }
  },
  camera(message) {
    menu.cameraUpdated(message.vehicle, message.taken_at);
  },
  pong(message) {
    clock.sync(message.server_time);
  },
};

const link = new LiveLink(config.live_path, {
  onMessage: (message) => handlers[message.type]?.(message),
  onState: (state) => {
    linkState = state;
    showLink();
    if (state.state === "lost" && state.attempt === 2) checkStillLoggedIn();
  },
});

// A socket refused because the session ended looks like any lost link from the
// browser's side; ask the API once, and offer the login instead of retrying forever.
async function checkStillLoggedIn() {
  try {
    await api(`/api/v1/farms/${encodeURIComponent(config.farm.slug)}/`);
  } catch (problem) {
    if (problem.status === 401 || problem.status === 403 || problem.status === 404) {
      link.stop();
      linkState = { state: "logged-out" };
      $("link-dot").dataset.state = "lost";
      $("link-retry").hidden = true;
      $("link-banner").hidden = false;
      $("link-text").innerHTML = `${gettext("You are logged out.")} <a href="/login/?next=${encodeURIComponent(location.pathname)}" style="color:#fff">${gettext("Log in again")}</a>`;
    }
  }
}

function showLink() {
  $("link-dot").dataset.state = linkState.state;
  $("link-dot").title = { live: gettext("Live"), lost: gettext("Connection lost"), connecting: gettext("Connecting") }[linkState.state];
  $("link-banner").hidden = linkState.state !== "lost";
  if (linkState.state === "lost") {
    const seconds = Math.max(0, Math.ceil((linkState.retryAt - Date.now()) / 1000));
    $("link-text").textContent = interpolate(gettext("Connection lost: the map is not live. Reconnecting in %(seconds)s s…"), { seconds }, true);
  }
}

$("link-retry").addEventListener("click", () => link.retryNow());

// --- the farm's fixed things ---

async function loadFarm() {
  const farm = encodeURIComponent(config.farm.slug);
  try {
    const [fields, places, routes] = await Promise.all([
      listAll(`/api/v1/fields/?farm=${farm}`),
      listAll(`/api/v1/places/?farm=${farm}`),
      listAll(`/api/v1/routes/?farm=${farm}`),
    ]);
    Object.assign(store, { fields, places, routes });
    farmLayer.showFields(fields);
    farmLayer.showPlaces(places);
    tasksPanel.shape = ""; // task labels name their routes: draw them again
    store.changed("tasks");
  } catch (problem) {
    toast(interpolate(gettext("Could not load the fields and routes: %(reason)s"), { reason: problem.message }, true), true);
  }
}

// The first view: the whole farm on a desk; on a phone, where the vehicles are
// (the small screen cannot show a whole farm legibly).
function fitFarm(vehicleStates) {
  const points = vehicleStates.filter((v) => v.lat != null).map((v) => [v.lat, v.lon]);
  let bounds = L.latLngBounds(points);
  const phone = window.innerWidth <= 700;
  if (phone && bounds.isValid()) bounds = bounds.pad(0.4);
  else if (config.farm.boundary) bounds.extend(L.geoJSON(config.farm.boundary).getBounds());
  if (bounds.isValid()) map.fitBounds(bounds, { padding: [30, 30], maxZoom: 18 });
}

async function prefillTrails(vehicleStates) {
  const start = new Date(clock.serverNow() - TRAIL_PREFILL_MS).toISOString();
  for (const vehicle of vehicleStates) {
    if (vehicle.kind === "charging_station" || vehicle.lat == null) continue;
    api(`/api/v1/vehicles/${vehicle.id}/track/?start=${encodeURIComponent(start)}&max_points=300`)
      .then((points) => vehicles.prefillTrail(vehicle.id, points))
      .catch(() => {});
  }
}

// --- controls ---

function toast(text, bad = false) {
  const element = $("toast");
  element.textContent = text;
  element.classList.toggle("bad", bad);
  element.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { element.hidden = true; }, bad ? 8000 : 4000);
}

function openPanel(which) {
  closeSheets();
  $("side-panel").hidden = false;
  $("tab-tasks").setAttribute("aria-selected", String(which === "tasks"));
  $("tab-events").setAttribute("aria-selected", String(which === "events"));
  $("tasks-panel").hidden = which !== "tasks";
  $("events-panel").hidden = which !== "events";
  tasksPanel.render();
  eventsPanel.render();
}

$("open-tasks").addEventListener("click", () => openPanel("tasks"));
$("open-events").addEventListener("click", () => openPanel("events"));
$("tab-tasks").addEventListener("click", () => openPanel("tasks"));
$("tab-events").addEventListener("click", () => openPanel("events"));
$("side-panel").querySelector("[data-close]").addEventListener("click", () => { $("side-panel").hidden = true; });

$("stop-all").addEventListener("click", async () => {
  // Stop never asks for confirmation: one tap, at once.
  try {
    const answer = await api(`/api/v1/farms/${encodeURIComponent(config.farm.slug)}/stop-all`, { method: "POST" });
    toast(stopAllText(answer.stopped));
  } catch (problem) {
    toast(problem.message, true);
  }
});

if ($("draw-field")) {
  drawing = new FieldDrawing({ map, sheet: $("draw-sheet"), farm: config.farm.slug,
    onEdit: (field) => farmLayer.hidePoints(field?.id),
    onSaved: (field) => {
      toast(interpolate(gettext("Field %(name)s saved (%(area)s)."), { name: field.name, area: area(field.area_ha) }, true));
      loadFarm();
    } });
  $("draw-field").addEventListener("click", () => {
    closeSheets();
    drawing.start();
  });
}

document.addEventListener("keydown", (event) => {
  if (event.key === "Escape") closeSheets();
});

// Offline is judged here as well: a vehicle that stops reporting turns grey
// OFFLINE_AFTER seconds after its last report even when no message says so.
setInterval(() => {
  vehicles.repaintAll();
  tasksPanel.render();
  menu.refresh();
  renderVehicleBar();
  if (linkState.state === "lost") showLink();
}, 500);

window.fleet = { store, map, vehicles, link };
loadFarm();
link.start();
