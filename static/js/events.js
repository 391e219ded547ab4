// Events in the farmer's words, each with its weight: information (a task done,
// charging started), a warning (battery low, a strip left uncovered) or danger
// (a vehicle offline, a failed task, a robot outside the fence). Only warnings
// and danger pop up on the map; a success never looks like an alarm.

export const EVENT_WORDS = {
  offline: gettext("Vehicle offline"),
  online: gettext("Vehicle back online"),
  battery_low: gettext("Battery low"),
  left_boundary: gettext("Left the field or farm boundary"),
  leader_lost: gettext("Follower halted: leader link lost"),
  task_failed: gettext("Task failed"),
  task_succeeded: gettext("Task succeeded"),
  charging_started: gettext("Charging started"),
  charging_finished: gettext("Charging finished"),
  import_failed: gettext("File import failed"),
  stop: gettext("Stop"),
  release: gettext("Stop lifted"),
  uncovered_strip: gettext("Strip left uncovered"),
  samples_set_aside: gettext("Samples set aside by the vehicle"),
};

const DANGER = new Set(["offline", "task_failed", "left_boundary", "leader_lost"]);
const WARNING = new Set(["battery_low", "uncovered_strip", "import_failed", "samples_set_aside", "stop"]);

export function severity(event) {
  if (DANGER.has(event.kind)) return "danger";
  if (WARNING.has(event.kind)) return "warning";
  return "info";
}
