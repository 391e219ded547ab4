// The worked swaths on the map: a layer that grows while the vehicles work.
// The work records are written by a periodic job (tasks/work/tracker.py), not by
// the report request, so the live socket never carries them: the layer asks
// /api/v1/work/areas/ every few seconds for the pieces after the last it drew.

import { api } from "./api.js";

const POLL_MS = 3000;
const COLOURS = ["#2e7d32", "#1565c0", "#ef6c00", "#6a1b9a", "#00838f", "#c62828"];
// Translated where the page provides Django's JavaScript catalogue; English otherwise.
const gettext = (text) => (window.gettext ? window.gettext(text) : text);

export class SwathLayer {
  // `query` narrows what is drawn: {farm} for the live map, {field, day} for a field's page.
  constructor(map, query, { live = true, onTotals = null } = {}) {
    this.map = map;
    this.query = query;
    this.live = live;
    this.onTotals = onTotals;
    this.after = 0;
    this.count = 0;
    this.totals = new Map();
    this.layer = L.geoJSON(null, {
      style: (feature) => ({
        color: COLOURS[feature.properties.vehicle % COLOURS.length],
        weight: 0,
        fillOpacity: 0.35,
      }),
      interactive: false,
    }).addTo(map);
    this.layer.getPane().classList.add("swaths");
  }

  async start() {
    await this.poll();
    if (this.live) this.timer = setInterval(() => this.poll(), POLL_MS);
  }

  async poll() {
    if (this.busy) return;
    this.busy = true;
    try {
      let more = true;
      while (more) {
        const params = new URLSearchParams({ ...this.query, after: String(this.after) });
        const answer = await api(`/api/v1/work/areas/?${params}`);
        for (const feature of answer.features) this.layer.addData(feature);
        this.count += answer.features.length;
        for (const total of answer.fields) this.totals.set(`${total.field}/${total.day}`, total);
        this.after = answer.last;
        more = answer.more;
      }
      document.body.dataset.swaths = String(this.count);
      if (this.onTotals) this.onTotals([...this.totals.values()]);
    } catch {
      // The next poll tries again; the map stays as it was.
    } finally {
      this.busy = false;
    }
  }
}

export function coveredWords(total) {
  const covered = (100 * total.share_covered).toFixed(1);
  const twice = (100 * total.share_twice).toFixed(1);
  return `${covered} % ${gettext("covered")}, ${twice} % ${gettext("covered twice")}`;
}
