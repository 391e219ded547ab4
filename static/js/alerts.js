// My e-mail alerts on the fleet page: which kinds of event of this farm reach me
// by e-mail (each member chooses for themself), and the address they go to.

import { api } from "./api.js";
import { EVENT_WORDS, severity } from "./events.js";
import { escapeHtml } from "./status.js";

const say = (text, values) => interpolate(text, values, true);

export async function showAlerts(form, address, farm) {
  const url = `/api/v1/farms/${encodeURIComponent(farm)}/notifications`;
  const mine = await api(url);
  address.textContent = mine.email
    ? say(gettext("They go to %(email)s."), { email: mine.email })
    : gettext("Your account has no e-mail address yet: ask the farm's administrator to add one.");
  // The dangerous kinds first: those are the ones a farmer wants in his pocket.
  const order = { danger: 0, warning: 1, info: 2 };
  const kinds = Object.keys(EVENT_WORDS).sort((a, b) => order[severity({ kind: a })] - order[severity({ kind: b })]);
  form.querySelector(".alert-kinds").innerHTML = kinds.map((kind) => `<label class="tick">
    <input type="checkbox" name="kind" value="${kind}"${mine.email_kinds.includes(kind) ? " checked" : ""}>
    <span>${escapeHtml(EVENT_WORDS[kind])}</span></label>`).join("");
  form.onsubmit = async (event) => {
    event.preventDefault();
    const result = form.querySelector(".result");
    const chosen = [...form.querySelectorAll("input[name=kind]:checked")].map((box) => box.value);
    try {
      await api(url, { method: "PUT", body: { email_kinds: chosen } });
      result.innerHTML = `<div class="ok" role="status">${escapeHtml(gettext("Saved."))}</div>`;
    } catch (problem) {
      result.innerHTML = `<div class="alert" role="alert">${escapeHtml(problem.message)}</div>`;
    }
  };
}
