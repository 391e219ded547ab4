// A vehicle's contextual menu, exactly the paper's Table 1: the commands come
// from the server (vehicle.commands), each with the picks it needs (forms.js).
// Motion commands ask for confirmation; Stop never does. What cannot be done
// now is greyed with the reason (Unplug with nothing plugged); a Stop in force
// shows who gave it and offers Release; an offline vehicle says so before a
// command is picked, and a command for it waits a while, saying until when.
// The answer shown is the last word: a command the vehicle then refuses turns
// the green "Sent" into one red message. A viewer sees every button disabled.

import { api } from "./api.js";
import { COMMAND_LABELS, describe, dockedRobots, explainFollow, FORMS, readParams } from "./forms.js";
import {
  ago, batteryText, clockTime, escapeHtml, isOnline, STATUS_WORDS, statusOf, stopText, words,
} from "./status.js";
import { speed } from "./format.js";
import { phrase } from "./said.js";
import { currentTask, progressText } from "./tasks.js";

const say = (text, values) => interpolate(text, values, true);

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
    this.sentTask = null; // the task this menu sent, watched until the vehicle answers
    sheet.querySelector("[data-close]").addEventListener("click", () => this.close());
  }

  get vehicle() {
    return this.store.vehicles.get(this.vehicleId);
  }

  get offline() {
    return !isOnline(this.vehicle, this.config.offline_after);
  }

  open(id) {
    this.vehicleId = id;
    this.sentTask = null;
    const vehicle = this.vehicle;
    this.sheet.hidden = false;
    this.sheet.dataset.vehicle = id;
    this.title.textContent = vehicle.name;
    this.body.innerHTML = `<p class="kind">${escapeHtml(this.config.kinds[vehicle.kind] || words(vehicle.kind))}</p>
      <div class="notes"></div><dl class="facts"></dl><div class="actions"></div>
      <div class="result" aria-live="polite"></div>`;
    this.body.querySelector(".notes").addEventListener("click", (event) => {
      if (event.target.closest("[data-release]")) this.confirmRelease();
    });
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
      <dt>${gettext("Status")}</dt><dd><span class="chip status-${status}" data-status="${status}">${STATUS_WORDS[status]}</span>
        ${vehicle.stop ? ` (${gettext("stopped")})` : ""}</dd>
      ${shownBattery(vehicle) ? `<dt>${gettext("Battery")}</dt><dd class="battery-value">${batteryText(vehicle.battery)}</dd>` : ""}
      <dt>${gettext("Doing")}</dt><dd>${escapeHtml(words(vehicle.state))}</dd>
      ${drives(vehicle) && vehicle.speed != null ? `<dt>${gettext("Speed")}</dt><dd>${speed(vehicle.speed)}</dd>` : ""}
      <dt>${gettext("Last seen")}</dt><dd>${ago(vehicle.last_seen)}</dd>
      ${task ? `<dt>${gettext("Task")}</dt><dd>${escapeHtml(COMMAND_LABELS[task.kind] || task.kind)} · ${escapeHtml(words(task.state))} · ${escapeHtml(progressText(task))}${this.store.leftOf?.(task) ? ` · <span class="left">${escapeHtml(this.store.leftOf(task))}</span>` : ""}</dd>` : ""}`;
    this.showNotes();
    this.showWhatIsPossible();
    this.watchSentTask();
  }

  // A Stop in force (with Release), the vehicle offline, or why it waits: before any pick.
  showNotes() {
    const box = this.body.querySelector(".notes");
    if (box.querySelector(".confirm")) return; // a Release being confirmed stays put
    const vehicle = this.vehicle;
    const notes = [];
    if (vehicle.stop) {
      const release = this.config.can_command
        ? `<button type="button" class="primary small" data-release>${gettext("Release")}</button>` : "";
      notes.push(`<div class="note stop-note"><strong>${escapeHtml(stopText(vehicle))}</strong>${release}</div>`);
    }
    if (this.offline) {
      notes.push(`<div class="note offline-note"><strong>${escapeHtml(say(gettext("%(name)s is offline"), { name: vehicle.name }))}</strong>
        ${escapeHtml(say(gettext("(last report %(ago)s). A command waits up to %(wait)s s for it to come back, then gives up. Stop always goes through."), { ago: ago(vehicle.last_seen), wait: this.config.offline_command_wait }))}</div>`);
    }
    if (vehicle.waiting && !this.offline) {
      notes.push(`<div class="note waiting-note">${escapeHtml(words(phrase(vehicle.waiting)))}</div>`);
    }
    const html = notes.join("");
    if (box.dataset.shown !== html) {
      box.dataset.shown = html;
      box.innerHTML = html;
    }
  }

  confirmRelease() {
    const box = this.body.querySelector(".notes");
    box.innerHTML = `<div class="confirm"><p>${escapeHtml(describe(this.store, this.vehicle, "release", {}))}</p>
      <div class="form-actions"><button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="button" class="primary" data-confirm>${gettext("Release")}</button></div></div>`;
    box.dataset.shown = "";
    const done = () => { box.innerHTML = ""; this.refresh(); };
    box.querySelector("[data-cancel]").addEventListener("click", done);
    box.querySelector("[data-confirm]").addEventListener("click", async () => {
      box.innerHTML = "";
      await this.send("release", {});
    });
    box.querySelector("[data-confirm]").focus();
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
    actions.innerHTML = `<ul class="menu" aria-label="${escapeHtml(say(gettext("Commands for %(name)s"), { name: vehicle.name }))}">
      ${vehicle.commands.map((command) => `<li><button type="button" data-command="${command}"
        class="${command === "stop" ? "danger" : ""}"${disabled}>${COMMAND_LABELS[command] || words(command)}</button></li>`).join("")}
      </ul><p class="menu-note why-not" hidden></p>${this.config.can_command ? "" : `<p class="menu-note">${escapeHtml(say(gettext("You are a %(role)s of this farm: you can see the commands but not send them."), { role: this.config.role_label || this.config.role }))}</p>`}`;
    for (const button of actions.querySelectorAll("[data-command]")) {
      button.addEventListener("click", () => this.choose(button.dataset.command));
    }
    this.showWhatIsPossible();
  }

  // Grey what the vehicle cannot do now, and say why under the menu.
  showWhatIsPossible() {
    const buttons = this.body.querySelectorAll(".menu [data-command]");
    if (!buttons.length || !this.config.can_command) return;
    const reasons = [];
    for (const button of buttons) {
      const why = whyNot(this.store, this.vehicle, button.dataset.command);
      button.disabled = Boolean(why);
      button.title = why;
      if (why) reasons.push(`${COMMAND_LABELS[button.dataset.command]}: ${why}.`);
    }
    const note = this.body.querySelector(".why-not");
    note.textContent = reasons.join(" ");
    note.hidden = !reasons.length;
  }

  choose(command) {
    this.result("");
    if (!FORMS[command]) {
      if (this.offline && command !== "stop") this.confirmOffline(command, {}, this.body.querySelector(".actions"));
      else this.send(command, {});
      return;
    }
    const actions = this.body.querySelector(".actions");
    actions.innerHTML = `<form class="command-form" data-command="${command}" novalidate>
      <h3>${COMMAND_LABELS[command]}</h3>${FORMS[command](this.store, this.vehicle)}
      <div class="form-actions"><button type="button" data-back>${gettext("Back")}</button>
      <button type="submit" class="primary">${COMMAND_LABELS[command]}…</button></div>
      <div class="confirm" hidden></div></form>`;
    const form = actions.querySelector("form");
    form.querySelector("[data-back]").addEventListener("click", () => this.showMenu());
    form.addEventListener("change", () => this.previewPick(form));
    form.addEventListener("input", () => explainFollow(form, this.store, this.vehicle));
    form.addEventListener("submit", (event) => {
      event.preventDefault();
      this.confirmOrSend(form, command);
    });
    this.previewPick(form);
  }

  previewPick(form) {
    form.querySelector(".confirm").hidden = true;
    explainFollow(form, this.store, this.vehicle);
    const routeId = form.elements.route_id?.value;
    const fieldId = form.elements.field_id?.value;
    const vehicle = this.vehicle;
    const here = vehicle.lat != null ? [vehicle.lat, vehicle.lon] : null;
    if (routeId) this.farmLayer.previewRoute(this.store.routes.find((r) => String(r.id) === routeId), here);
    else if (fieldId) this.farmLayer.highlightField(this.store.fields.find((f) => String(f.id) === fieldId), here);
  }

  confirmOrSend(form, command) {
    const params = readParams(form);
    if (this.offline) {
      this.confirmOffline(command, params, form);
      return;
    }
    if (!this.config.motion_commands.includes(command)) {
      this.send(command, params);
      return;
    }
    this.ask(form, describe(this.store, this.vehicle, command, params), gettext("Confirm"),
      () => this.send(command, params));
  }

  // An offline vehicle: the command is sent only to wait, and the farmer is told until when.
  confirmOffline(command, params, where) {
    const vehicle = this.vehicle;
    const until = clockTime(new Date(Date.now() + this.config.offline_command_wait * 1000));
    const what = describe(this.store, vehicle, command, params).replace(` ${gettext("Send it?")}`, "");
    this.ask(where, say(gettext("%(name)s is offline. %(what)s It waits for %(name)s to come back until about %(until)s, then gives up."),
      { name: vehicle.name, what, until }), gettext("Send and wait"), () => this.send(command, params, true));
  }

  ask(where, question, yes, onYes) {
    let box = where.querySelector(".confirm");
    if (!box) {
      box = document.createElement("div");
      box.className = "confirm";
      where.append(box);
    }
    box.hidden = false;
    box.innerHTML = `<p>${escapeHtml(question)}</p>
      <div class="form-actions"><button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="button" class="primary" data-confirm>${escapeHtml(yes)}</button></div>`;
    box.querySelector("[data-cancel]").addEventListener("click", () => { box.hidden = true; });
    box.querySelector("[data-confirm]").addEventListener("click", onYes);
    box.querySelector("[data-confirm]").focus();
  }

  async send(command, params, wait = false) {
    const vehicle = this.vehicle;
    const body = { vehicle: vehicle.id, kind: command, params };
    if (wait) body.when_offline = "wait";
    let answer;
    try {
      answer = await api("/api/v1/tasks/", { method: "POST", body });
    } catch (problem) {
      this.refused(command, params, problem);
      return;
    }
    this.sentTask = answer && answer.id ? answer.id : null;
    if (this.sentTask) this.store.upsertTask(answer);
    this.showMenu();
    const name = vehicle.name;
    if (command === "stop") this.result(say(gettext("%(name)s is told to stop."), { name }), "ok");
    else if (command === "release") {
      this.result(say(gettext("%(name)s is released: it stays still until you give it a task."), { name }), "ok");
    } else if (wait) {
      this.result(say(gettext("Waiting for %(name)s to come back, gives up at %(until)s."),
        { name, until: clockTime(answer.expires_at) }), "wait");
    } else this.result(say(gettext("Sent: %(command)s. Follow it in the task list."), { command: COMMAND_LABELS[command] }), "ok");
  }

  refused(command, params, problem) {
    if (problem.field !== "when_offline") {
      this.result(problem.message, "alert");
      return;
    }
    // It went offline since the menu was drawn: nothing was sent; offer to wait.
    const vehicle = this.vehicle;
    this.result(say(gettext("%(name)s is offline: the command was not sent."), { name: vehicle.name }), "alert");
    const box = this.body.querySelector(".result .alert");
    const retry = document.createElement("button");
    retry.type = "button";
    retry.className = "small";
    retry.textContent = say(gettext("Send and wait %(wait)s s"), { wait: this.config.offline_command_wait });
    retry.addEventListener("click", () => this.send(command, params, true));
    box.append(" ", retry);
  }

  // The vehicle's own answer to what this menu sent: a refusal replaces "Sent".
  watchSentTask() {
    const task = this.sentTask && this.store.tasks.get(this.sentTask);
    if (!task || task.vehicle !== this.vehicleId) return;
    const vehicle = this.vehicle;
    const label = COMMAND_LABELS[task.kind] || words(task.kind);
    if (task.state === "failed") {
      this.sentTask = null;
      this.result(say(gettext("%(name)s refused %(command)s: %(reason)s"),
        { name: vehicle.name, command: label, reason: phrase(task.message) || gettext("no reason given") }), "alert");
    } else if (task.state === "expired") {
      this.sentTask = null;
      this.result(say(gettext("%(name)s did not come back in time: %(command)s gave up at %(until)s."),
        { name: vehicle.name, command: label, until: clockTime(task.expires_at) }), "alert");
    } else if (task.state === "running" && this.resultKind === "wait") {
      this.result(say(gettext("%(name)s is back and on it: %(command)s."), { name: vehicle.name, command: label }), "ok");
    }
  }

  result(text, kind = "ok") {
    this.resultKind = text ? kind : "";
    const box = this.body.querySelector(".result");
    const role = kind === "alert" ? "alert" : "status";
    box.innerHTML = text ? `<div class="${kind}" role="${role}">${escapeHtml(text)}</div>` : "";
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
      this.body.querySelector(".camera-time").textContent = takenAt ? say(gettext("Taken %(ago)s"), { ago: ago(takenAt) }) : "";
    };
    next.onerror = () => {
      if (!image.src) this.body.querySelector(".camera-missing").hidden = false;
    };
    next.src = `/api/v1/vehicles/${this.vehicleId}/camera/?t=${stamp}`;
  }
}

// Why a command cannot be given now ("" when it can): the station's cable.
function whyNot(store, vehicle, command) {
  if (command === "unplug_cable" && vehicle.state !== "plugged") {
    return gettext("nothing is plugged in");
  }
  if (command === "plug_cable") {
    if (vehicle.state !== "at_wall") return say(gettext("the cable is busy (%(doing)s)"), { doing: words(vehicle.state).toLowerCase() });
    if (!dockedRobots(store, vehicle).length) return gettext("no robot is standing at the station");
  }
  return "";
}

// A charging station has no battery of its own to show; the manned tractor's is in its
// camera view (shown once, large).
function shownBattery(vehicle) {
  return vehicle.kind === "robot_tractor" && vehicle.battery != null;
}

// Only what drives has a speed worth showing (the station's arm reports 0.0).
function drives(vehicle) {
  return vehicle.kind !== "charging_station";
}

function cameraView(vehicle) {
  return `<p class="battery-big">${gettext("Battery")} <strong>${batteryText(vehicle.battery)}</strong></p>
    <h3>${gettext("Roof camera")}</h3>
    <img class="camera" alt="${escapeHtml(say(gettext("Latest picture from %(name)s's roof camera"), { name: vehicle.name }))}" hidden>
    <p class="camera-missing" hidden>${gettext("No camera picture yet.")}</p>
    <p class="camera-time menu-note"></p>
    <p><a class="button-link" href="/cab/${vehicle.id}/">${gettext("Cab screen for the tractor's tablet")}</a></p>`;
}
