// The task panel (each vehicle's current and queued tasks, live, and history)
// and the events panel (with acknowledge). Both update in place while their
// shape stays the same, so a button under the farmer's thumb is not replaced.
// A vehicle that waits says why under its name; a following task says how it
// goes instead of a percentage; a command waiting for an offline vehicle says
// until when.

import { api } from "./api.js";
import { COMMAND_LABELS } from "./forms.js";
import { ago, escapeHtml, STATUS_WORDS, statusOf, words } from "./status.js";
import { EVENT_WORDS, severity } from "./events.js";
import { isOpen, progressText, waitText } from "./tasks.js";
import { eventText, phrase } from "./said.js";

const HISTORY_PER_VEHICLE = 8;

export class TaskPanel {
  constructor(element, store, config, toast) {
    this.element = element;
    this.store = store;
    this.config = config;
    this.toast = toast;
    this.shape = "";
    element.addEventListener("click", (event) => {
      const button = event.target.closest("[data-cancel-task]");
      if (button) this.cancel(Number(button.dataset.cancelTask));
    });
  }

  render() {
    const groups = this.groups();
    const shape = JSON.stringify(groups.map((g) => [g.vehicle.id, g.open.map((t) => t.id),
      g.history.map((t) => t.id)]));
    if (shape === this.shape) {
      for (const task of this.store.tasks.values()) this.update(task);
      for (const group of groups) this.updateVehicle(group.vehicle);
      return;
    }
    this.shape = shape;
    const open = this.element.querySelector("details.history[open]");
    const openVehicle = open?.dataset.vehicle;
    this.element.innerHTML = groups.length ? groups.map((g) => this.group(g)).join("")
      : `<p class="empty">${gettext("No vehicles yet.")}</p>`;
    if (openVehicle) this.element.querySelector(`details[data-vehicle="${openVehicle}"]`)?.setAttribute("open", "");
  }

  groups() {
    const vehicles = [...this.store.vehicles.values()].sort((a, b) => a.name.localeCompare(b.name));
    const tasks = [...this.store.tasks.values()];
    return vehicles.map((vehicle) => {
      const mine = tasks.filter((t) => t.vehicle === vehicle.id);
      return {
        vehicle,
        open: mine.filter(isOpen).sort((a, b) => a.id - b.id),
        history: mine.filter((t) => !isOpen(t)).sort((a, b) => b.id - a.id).slice(0, HISTORY_PER_VEHICLE),
      };
    });
  }

  group({ vehicle, open, history }) {
    const status = statusOf(vehicle, this.config.offline_after);
    return `<section class="vehicle-tasks" data-vehicle="${vehicle.id}">
      <h3>${escapeHtml(vehicle.name)} <span class="chip status-${status}" data-status="${status}">${STATUS_WORDS[status]}</span></h3>
      <p class="waiting" ${this.waiting(vehicle) ? "" : "hidden"}>${escapeHtml(this.waiting(vehicle))}</p>
      ${open.length ? open.map((t, i) => this.task(t, i === 0 ? gettext("Now") : gettext("Queued"))).join("")
        : `<p class="empty">${gettext("Nothing to do.")}</p>`}
      ${history.length ? `<details class="history" data-vehicle="${vehicle.id}"><summary>${interpolate(gettext("History (%(count)s)"), { count: history.length }, true)}</summary>
        ${history.map((t) => this.task(t, "")).join("")}</details>` : ""}</section>`;
  }

  task(task, place) {
    const cancel = isOpen(task) && this.config.can_command
      ? `<button type="button" class="small" data-cancel-task="${task.id}">${gettext("Cancel")}</button>` : "";
    return `<article class="task state-${task.state}" data-task="${task.id}" data-state="${task.state}" data-kind="${task.kind}"
      data-progress="${task.progress}">
      <div class="line"><span class="what">${place ? `${place}: ` : ""}${escapeHtml(this.label(task))}</span>${cancel}</div>
      <div class="line"><span class="state">${escapeHtml(words(task.state))}</span>
        <span class="percent">${escapeHtml(progressText(task))}</span></div>
      <div class="progress" role="progressbar" aria-valuemin="0" aria-valuemax="100"
        aria-valuenow="${Math.round(task.progress * 100)}"><div style="width:${task.progress * 100}%"></div></div>
      <div class="message">${escapeHtml(this.message(task))}</div></article>`;
  }

  // What the task's line under the bar says: waiting for its vehicle, or the vehicle's words.
  message(task) {
    const vehicle = this.store.vehicles.get(task.vehicle);
    const waiting = waitText(task, vehicle, this.config.offline_after);
    if (waiting) return waiting.charAt(0).toUpperCase() + waiting.slice(1);
    // A following task's words are its progress already; a route says what is left.
    if (task.kind === "follow_leader" && task.state === "running") return "";
    const left = this.store.leftOf?.(task);
    return [phrase(task.message), left].filter(Boolean).join(" · ");
  }

  waiting(vehicle) {
    return vehicle.waiting && statusOf(vehicle, this.config.offline_after) !== "offline"
      ? words(phrase(vehicle.waiting)) : "";
  }

  // What and where: the route, field, leader or station, when the page knows it.
  label(task) {
    const what = COMMAND_LABELS[task.kind] || words(task.kind);
    const named = (items, id) => id && items.find((item) => item.id === id)?.name;
    const vehicles = [...this.store.vehicles.values()];
    const target = named(this.store.routes, task.route) || named(this.store.fields, task.field)
      || named(vehicles, task.leader) || named(vehicles, task.station);
    return target ? `${what} · ${target}` : what;
  }

  update(task) {
    const element = this.element.querySelector(`[data-task="${task.id}"]`);
    if (!element) return;
    const percent = Math.round(task.progress * 100);
    element.className = `task state-${task.state}`;
    element.dataset.state = task.state;
    element.dataset.progress = task.progress;
    element.querySelector(".state").textContent = words(task.state);
    element.querySelector(".percent").textContent = progressText(task);
    element.querySelector(".progress").setAttribute("aria-valuenow", percent);
    element.querySelector(".progress > div").style.width = `${task.progress * 100}%`;
    element.querySelector(".message").textContent = this.message(task);
  }

  updateVehicle(vehicle) {
    const chip = this.element.querySelector(`.vehicle-tasks[data-vehicle="${vehicle.id}"] .chip`);
    if (!chip) return;
    const status = statusOf(vehicle, this.config.offline_after);
    chip.className = `chip status-${status}`;
    chip.dataset.status = status;
    chip.textContent = STATUS_WORDS[status];
    const waiting = chip.closest(".vehicle-tasks").querySelector(".waiting");
    waiting.textContent = this.waiting(vehicle);
    waiting.hidden = !waiting.textContent;
  }

  async cancel(id) {
    try {
      this.store.upsertTask(await api(`/api/v1/tasks/${id}/cancel/`, { method: "POST" }));
    } catch (problem) {
      this.toast(problem.message, true);
    }
  }
}

export class EventPanel {
  constructor(element, store, config, toast) {
    this.element = element;
    this.store = store;
    this.config = config;
    this.toast = toast;
    element.addEventListener("click", (event) => {
      const button = event.target.closest("[data-acknowledge]");
      if (button) this.acknowledge(Number(button.dataset.acknowledge), button);
      const all = event.target.closest("[data-acknowledge-all]");
      if (all) this.acknowledgeAll(all);
    });
  }

  render() {
    const events = [...this.store.events.values()].sort((a, b) => b.time.localeCompare(a.time));
    if (!events.length) {
      this.element.innerHTML = `<p class="empty">${gettext("Nothing has happened yet.")}</p>`;
      return;
    }
    const open = events.filter((event) => !event.acknowledged).length;
    const all = open && this.config.can_command
      ? `<div class="events-head"><button type="button" class="small" data-acknowledge-all>${interpolate(gettext("Acknowledge all (%(count)s)"), { count: open }, true)}</button></div>` : "";
    this.element.innerHTML = all + events.map((event) => this.event(event)).join("");
  }

  event(event) {
    const vehicle = this.store.vehicles.get(event.vehicle);
    const button = !event.acknowledged && this.config.can_command
      ? `<button type="button" class="small" data-acknowledge="${event.id}">${gettext("Acknowledge")}</button>` : "";
    return `<div class="event severity-${severity(event)}${event.acknowledged ? "" : " open"}" data-event="${event.id}" data-severity="${severity(event)}">
      <div class="text"><strong>${escapeHtml(EVENT_WORDS[event.kind] || words(event.kind))}</strong>${vehicle ? ` · ${escapeHtml(vehicle.name)}` : ""}
      <div>${escapeHtml(eventText(event))}</div><time datetime="${event.time}">${ago(event.time)}</time></div>${button}</div>`;
  }

  // One tap for every open event of the farm: the server marks them all in one go.
  async acknowledgeAll(button) {
    button.disabled = true;
    try {
      const answer = await api(`/api/v1/farms/${encodeURIComponent(this.config.farm.slug)}/events/acknowledge-all`, { method: "POST" });
      for (const id of answer.acknowledged_ids) {
        const known = this.store.events.get(id);
        if (known) this.store.events.set(id, { ...known, acknowledged: true });
      }
      this.store.changed("events");
    } catch (problem) {
      button.disabled = false;
      this.toast(problem.message, true);
    }
  }

  async acknowledge(id, button) {
    button.disabled = true;
    try {
      const event = await api(`/api/v1/events/${id}/acknowledge/`, { method: "POST" });
      this.store.upsertEvent({ ...this.store.events.get(id), acknowledged: event.acknowledged });
    } catch (problem) {
      button.disabled = false;
      this.toast(problem.message, true);
    }
  }
}
