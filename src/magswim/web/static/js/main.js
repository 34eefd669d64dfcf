// The app's entry: two tabs, the design studio and the operator console.
import { Studio } from "./studio.js";
import { Console } from "./console.js";

const studio = new Studio();
const operatorConsole = new Console(studio);
window.magswim = { studio, console: operatorConsole };  // for the browser tests and the curious

function show(tab) {
  for (const b of document.querySelectorAll(".tabs button")) b.setAttribute("aria-selected", String(b.dataset.tab === tab));
  for (const p of document.querySelectorAll(".pane")) p.hidden = p.id !== tab;
  if (tab === "console") operatorConsole.shown();
  window.dispatchEvent(new Event("resize"));  // Plotly sizes a plot drawn while hidden
}
for (const b of document.querySelectorAll(".tabs button")) b.addEventListener("click", () => show(b.dataset.tab));
if (location.hash === "#console") show("console");

studio.init().catch((err) => {
  document.getElementById("server-note").textContent = err.message;
});
operatorConsole.init().catch((err) => {
  document.getElementById("console-msg").textContent = err.message;
});
