// What the server and the vehicles say, in the page's language (vehicles/said.py hands
// the templates over already translated): an event from its words' key and values, and
// a vehicle's phrase through the patterns of what this project's agents say. Anything
// else (an older event, a robot written by someone else) is shown as it was said.
import { config } from "./api.js";
import { COMMAND_LABELS } from "./forms.js";
import { number } from "./format.js";

const NAMES = "abcdefgh";
let known = null;

function catalogue() {
  if (!known) {
    // The cab screen has a config of its own, without the templates: shown as said there.
    const said = document.getElementById("fleet-config") ? config().said : null;
    known = {
      events: said?.events || {},
      phrases: (said?.phrases || []).map(([pattern, template]) => [new RegExp(`^${pattern}$`), template]),
    };
  }
  return known;
}

function fill(template, values) {
  return interpolate(template, values, true).replaceAll("%%", "%");
}

function shownNumber(text) {
  if (!/^[0-9]+(\.[0-9]+)?$/.test(text)) return phrase(text);
  return number(Number(text), (text.split(".")[1] || "").length);  // as many decimals as said
}

// A vehicle's words: translated when they are one of the known phrases.
export function phrase(text) {
  if (!text) return "";
  for (const [pattern, template] of catalogue().phrases) {
    const found = pattern.exec(text);
    if (found) {
      const values = Object.fromEntries(found.slice(1).map((group, i) => [NAMES[i], shownNumber(group)]));
      return fill(template, values);
    }
  }
  return text;
}

function shownValue(name, value) {
  if (name === "words") return phrase(String(value));
  if (name === "task") return COMMAND_LABELS[value] || String(value);
  if (value == null) return gettext("unknown");
  return typeof value === "number" ? number(value, Number.isInteger(value) ? 0 : 1) : String(value);
}

// An event's text: from its words where the page knows them, else its stored English.
export function eventText(event) {
  const template = catalogue().events[event.text_key];
  if (!template) return event.message || "";
  const values = Object.fromEntries(Object.entries(event.params || {}).map(([name, value]) => [name, shownValue(name, value)]));
  return fill(template, values);
}
