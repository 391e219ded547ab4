// Coverage planning of a field on the fleet page: working width, headland and row
// direction, the plan drawn on the preview map with its length and time, and saved
// as a route for Follow waypoints. The server plans (tasks/coverage.py).

import { api } from "./api.js";
import { distance, duration, number, percent } from "./format.js";
import { escapeHtml } from "./status.js";

const say = (text, values) => interpolate(text, values, true);

export class CoveragePlanner {
  constructor({ card, showOnPreview, onSaved, robotSpeed }) {
    this.card = card;
    this.form = card.querySelector("form");
    this.showOnPreview = showOnPreview;
    this.onSaved = onSaved;
    this.robotSpeed = robotSpeed; // () => m/s the plan is timed at
    this.form.querySelector("[data-plan]").addEventListener("click", () => this.plan(true));
    this.form.querySelector("[data-cancel]").addEventListener("click", () => { card.hidden = true; });
    this.form.addEventListener("submit", (event) => {
      event.preventDefault();
      this.plan(false);
    });
  }

  open(field) {
    this.field = field;
    this.card.hidden = false;
    this.card.querySelector("h2").textContent = say(gettext("Plan coverage of %(name)s"), { name: field.name });
    this.form.elements.headland_m.value = field.headland_m;
    this.form.elements.name.value = say(gettext("%(name)s, rows"), { name: field.name });
    this.form.querySelector("[data-save]").disabled = true;
    this.form.querySelector(".coverage-summary").textContent = "";
    this.form.querySelector(".result").innerHTML = "";
    this.card.scrollIntoView({ behavior: "smooth", block: "nearest" });
  }

  body(preview) {
    const value = (name) => this.form.elements[name].value.trim();
    const body = { preview, working_width_m: Number(value("working_width_m")) };
    if (value("headland_m")) body.headland_m = Number(value("headland_m"));
    if (value("angle_deg")) body.angle_deg = Number(value("angle_deg"));
    if (!preview && value("name")) body.name = value("name");
    return body;
  }

  async plan(preview) {
    const result = this.form.querySelector(".result");
    result.innerHTML = "";
    let answer;
    try {
      answer = await api(`/api/v1/fields/${this.field.id}/coverage`, { method: "POST", body: this.body(preview) });
    } catch (problem) {
      result.innerHTML = `<div class="alert" role="alert">${escapeHtml(problem.message)}</div>`;
      return;
    }
    const line = L.polyline(answer.points, { color: "#6a1b9a", weight: 3, className: "coverage-plan" });
    this.showOnPreview(L.featureGroup([line]));
    const speed = this.robotSpeed();
    this.form.querySelector(".coverage-summary").textContent = say(
      gettext("%(rows)s rows, %(length)s, about %(time)s at %(speed)s km/h; %(covered)s of the field covered."),
      { rows: answer.swath_count, length: distance(answer.length_m), time: duration(answer.length_m / speed),
        speed: number(speed * 3.6, 1), covered: percent(answer.coverage_pct) },
    ) + (answer.warnings.length ? ` ${answer.warnings.join(" ")}` : "");
    this.form.querySelector("[data-save]").disabled = false;
    if (!preview && answer.route) {
      result.innerHTML = `<div class="ok" role="status">${escapeHtml(say(gettext("Saved as the route %(name)s: send a robot along it from its menu on the map."), { name: answer.route.name }))}</div>`;
      this.onSaved(answer.route);
    }
  }
}
