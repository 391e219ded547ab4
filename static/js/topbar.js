// The top bar's phone menu: below 700 px everything but Stop all (and Release
// all) folds behind "Menu"; a tap outside or Escape folds it again.

const bar = document.getElementById("topbar");
const toggle = document.getElementById("menu-toggle");

function fold(open) {
  bar.classList.toggle("menu-open", open);
  toggle.setAttribute("aria-expanded", String(open));
}

toggle.addEventListener("click", () => fold(!bar.classList.contains("menu-open")));
document.addEventListener("click", (event) => {
  if (!bar.contains(event.target)) fold(false);
});
document.addEventListener("keydown", (event) => {
  if (event.key === "Escape") fold(false);
});

// Pages without a live map of their own (upload, sessions) still have Stop all:
// one tap, never a confirmation, the answer in a toast.
if (bar.hasAttribute("data-standalone")) {
  const { api } = await import("./api.js");
  const stopAll = document.getElementById("stop-all");
  const toast = document.getElementById("toast");
  const say = (text, bad) => {
    toast.textContent = text;
    toast.classList.toggle("bad", bad);
    toast.hidden = false;
    clearTimeout(say.timer);
    say.timer = setTimeout(() => { toast.hidden = true; }, bad ? 8000 : 4000);
  };
  stopAll.addEventListener("click", async () => {
    try {
      const answer = await api(`/api/v1/farms/${encodeURIComponent(stopAll.dataset.farm)}/stop-all`, { method: "POST" });
      say(stopAllText(answer.stopped), false);
    } catch (problem) {
      say(problem.message, true);
    }
  });
}

export function stopAllText(count) {
  return interpolate(ngettext("Stop all: %(count)s vehicle told to stop.",
    "Stop all: %(count)s vehicles told to stop.", count), { count }, true);
}
