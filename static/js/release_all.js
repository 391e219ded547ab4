// "Release all" beside "Stop all": shown while any vehicle of the farm is
// stopped, it lifts every Stop after the farmer confirms. The vehicles stay
// still until they are given a task (a manned tractor's driver may drive on).

import { api } from "./api.js";
import { escapeHtml } from "./status.js";

export class ReleaseAll {
  constructor({ button, box, farm, stopped, toast }) {
    this.button = button;
    this.box = box;
    this.farm = farm;
    this.stopped = stopped; // () => the farm's stopped vehicles
    this.toast = toast;
    button.addEventListener("click", () => this.ask());
  }

  // Called whenever vehicles change: the button is there only while a Stop is in force.
  refresh() {
    const stopped = this.stopped();
    this.button.hidden = !stopped.length;
    if (!stopped.length) this.box.hidden = true;
  }

  ask() {
    const names = this.stopped().map((v) => v.name);
    this.box.hidden = false;
    const question = interpolate(gettext("Release all: lift the Stop of %(names)s? They stay still until you give them a task."),
      { names: names.join(", ") }, true);
    this.box.innerHTML = `<p>${escapeHtml(question)}</p>
      <div class="form-actions"><button type="button" data-cancel>${gettext("Cancel")}</button>
      <button type="button" class="primary" data-confirm>${gettext("Release all")}</button></div>`;
    this.box.querySelector("[data-cancel]").addEventListener("click", () => { this.box.hidden = true; });
    this.box.querySelector("[data-confirm]").addEventListener("click", () => this.send());
    this.box.querySelector("[data-confirm]").focus();
  }

  async send() {
    this.box.hidden = true;
    try {
      const answer = await api(`/api/v1/farms/${encodeURIComponent(this.farm)}/release-all`, { method: "POST" });
      this.toast(interpolate(ngettext("Release all: %(count)s vehicle released. It stays still until given a task.",
        "Release all: %(count)s vehicles released. They stay still until given a task.", answer.released),
      { count: answer.released }, true));
    } catch (problem) {
      this.toast(problem.message, true);
    }
  }
}
