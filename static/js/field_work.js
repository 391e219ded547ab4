// A field's page for one day: the field and every swath worked on it that day.

import { config as readConfig } from "./api.js";
import { createMap } from "./map.js";
import { SwathLayer } from "./swaths.js";

const config = readConfig();
const map = createMap(document.getElementById("field-map"), config);
const outline = L.geoJSON(config.field.boundary, {
  style: { color: "#33691e", weight: 2, fillOpacity: 0.05 },
  interactive: false,
}).addTo(map);
map.fitBounds(outline.getBounds(), { padding: [20, 20] });
// Today's page keeps growing while the machines work; another day's is drawn once.
const today = config.day === config.today;
new SwathLayer(map, { field: String(config.field.id), day: config.day }, { live: today }).start();
