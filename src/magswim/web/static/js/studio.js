// The design studio: the form made from the design schema, live results as you edit, compare, sweep.
import { api, el, fmt, download, plot, baseLayout, socketUrl } from "./api.js";
import { FlapAnimation } from "./anim.js";

const DEBOUNCE_MS = 150;
const COLORS = { F_m: "#1f77b4", F_e: "#d62728", F_f: "#2ca02c", F_c: "#9467bd", z: "#1f77b4" };

// The core's messages speak of a value as the CLI and design files read it (a plain number in SI
// units); the form reads a plain number in the unit shown beside its field, so its messages say so.
export function formWording(text, unit) {
  if (!unit) return text;
  return text.replace(/a plain number is read in SI units(?:, [^);:]+| \([^)]*\))/g,
                      `a plain number is read in the unit shown (${unit})`);
}

export class Studio {
  constructor() {
    this.schema = null;
    this.base = {};        // path -> {text, exact}: what the design had when opened
    this.inputs = {};      // path -> input/select element
    this.rows = {};        // path -> field row
    this.units = {};       // path -> the unit shown beside its field
    this.seq = 0;
    this.controller = null;
    this.timer = null;
    this.lastEdited = null;
    this.result = null;
    this.previousOutputs = {};
    this.b = null;         // {name, values, result}
    this.sweepId = null;
    this.anim = new FlapAnimation(document.getElementById("anim"), document.getElementById("anim-note"));
    this.msg = document.getElementById("toolbar-msg");
  }

  async init() {
    this.schema = await api("/api/schema");
    this.buildForm();
    this.wireToolbar();
    await this.refreshDesignList();
    await this.open("bundled", "paper-prototype");
  }

  // ------------------------------------------------------------------ the form
  buildForm() {
    const form = document.getElementById("design-form");
    form.textContent = "";
    for (const sec of this.schema.sections) {
      const det = el("details", { open: ["flap", "magnets", "rotor", "drive"].includes(sec.name) ? true : null },
                     el("summary", {}, `[${sec.name}]`, el("small", { text: sec.doc })));
      for (const f of sec.fields) det.append(this.fieldRow(f));
      form.append(det);
    }
  }

  fieldRow(f) {
    const id = `f-${f.path.replace(".", "-")}`;
    const tip = `${f.doc}\nsource: ${f.source}\nlimits: ${f.limits}` + (f.plausible ? `\nplausible: ${fmt(f.plausible[0], 3)}-${fmt(f.plausible[1], 3)} ${f.display_unit}` : "");
    let input;
    if (f.kind === "choice") {
      input = el("select", { id, name: f.path }, ...f.choices.map((c) => el("option", { value: c, text: c })));
      input.addEventListener("change", () => this.edited(f.path, 0));
    } else {
      input = el("input", { id, name: f.path, type: "text", maxlength: String(this.schema.limits.max_field_chars + 20),
                            spellcheck: "false", inputmode: f.kind === "choice" || f.kind === "orientation" ? null : "decimal" });
      input.addEventListener("input", () => this.edited(f.path, DEBOUNCE_MS));
    }
    const row = el("div", { class: "field", "data-path": f.path, title: tip },
      el("label", { for: id, text: f.path.split(".")[1] }), input,
      el("span", { class: "unit", text: f.display_label || "" }),
      f.plausible ? el("span", { class: "hint", text: `plausible ${fmt(f.plausible[0], 3)}–${fmt(f.plausible[1], 3)} ${f.display_label}` }) : null,
      el("div", { class: "msg", role: "alert" }));
    this.inputs[f.path] = input;
    this.rows[f.path] = row;
    this.units[f.path] = f.display_label || f.display_unit || "";
    return row;
  }

  values() {
    const out = {};
    for (const [path, input] of Object.entries(this.inputs)) {
      const b = this.base[path];
      out[path] = b && input.value === b.text ? b.exact : input.value;
    }
    return out;
  }

  name() { return document.getElementById("design-name").value || "design"; }

  setForm(form) {
    this.base = form.values;
    document.getElementById("design-name").value = form.name;
    for (const [path, input] of Object.entries(this.inputs)) {
      const v = form.values[path];
      input.value = v ? v.text : "";
      this.rows[path].classList.remove("edited");
    }
    this.edited(null, 0);
  }

  edited(path, delay) {
    if (path) {
      this.lastEdited = path;
      const b = this.base[path];
      this.rows[path].classList.toggle("edited", !b || this.inputs[path].value !== b.text);
    }
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.evaluate(), delay);
  }

  // ------------------------------------------------------------------ evaluate
  async evaluate() {
    if (this.controller) this.controller.abort();        // a stale request is cancelled
    const controller = new AbortController();
    this.controller = controller;
    const seq = ++this.seq;
    document.getElementById("result-status").classList.add("stale");
    try {
      const res = await api("/api/design/evaluate", { json: { values: this.values(), name: this.name() }, signal: controller.signal });
      if (seq !== this.seq) return;                       // an older answer arriving late is dropped
      this.render(res);
    } catch (err) {
      if (err.name === "AbortError") return;
      if (seq !== this.seq) return;
      this.renderFailure(err.message);
    }
  }

  clearMessages() {
    for (const row of Object.values(this.rows)) {
      row.classList.remove("has-error", "has-warning");
      const m = row.querySelector(".msg");
      m.textContent = ""; m.className = "msg";
    }
  }

  fieldMessage(path, text, kind) {
    const row = this.rows[path];
    if (!row) return false;
    text = formWording(text, this.units[path]);
    const m = row.querySelector(".msg");
    if (m.textContent) {
      if (kind === "warning" && m.classList.contains("error")) return true;
      m.append(el("br"));
    }
    m.append(text);
    m.classList.add(kind);
    row.classList.add(kind === "error" ? "has-error" : "has-warning");
    if (row.closest("details")) row.closest("details").open = true;
    return true;
  }

  render(res) {
    this.clearMessages();
    const general = document.getElementById("general-msgs");
    general.textContent = "";
    for (const [path, msg] of Object.entries(res.errors)) {
      if (!this.fieldMessage(path, msg, "error")) general.append(el("li", { class: "error", text: msg }));
      if (this.lastEdited && path !== this.lastEdited && this.rows[this.lastEdited] && !res.errors[this.lastEdited]) {
        this.fieldMessage(this.lastEdited, `see ${path}: ${formWording(msg, this.units[path])}`, "error");
      }
    }
    for (const [path, msgs] of Object.entries(res.warnings)) {
      for (const msg of msgs) if (!this.fieldMessage(path, msg, "warning")) general.append(el("li", { class: "warning", text: msg }));
    }
    for (const msg of res.general) general.append(el("li", { class: res.valid ? "warning" : "error", text: msg }));
    for (const [path, text] of Object.entries(res.derived || {})) {
      const input = this.inputs[path];
      if (input) input.placeholder = text ? `derived: ${text}` : "derived";
    }
    const status = document.getElementById("result-status");
    status.classList.remove("stale");
    const table = document.getElementById("outputs");
    if (!res.valid || !res.result) {
      status.textContent = "";
      if (res.valid) status.append(el("span", { class: "bad", text: "the solve failed" }),
                                   " (the message is above); the results below are the last solved design's");
      else status.append(el("span", { class: "bad", text: "invalid design" }),
                         ` – ${Object.keys(res.errors).length || 1} field(s) to fix; the results below are the last valid design's`);
      table.classList.add("stale");
      return;
    }
    table.classList.remove("stale");
    const r = res.result;
    this.result = r;
    status.textContent = "";
    status.append(el("span", { class: r.ok ? "ok" : "bad", text: r.status }), ` ${r.message} · ${r.penetration} · `,
                  el("span", { text: r.robot_torque ? r.robot_torque.text : "" }),
                  ` · solved in ${fmt(r.solve_ms, 3)} ms (${r.engine}, ${r.regime})`);
    if ((res.warnings["drive.stall_torque"] || []).some((w) => w.startsWith("motor stall"))) {
      status.append(" · ", el("span", { class: "bad stall", text: "motor stall" }));
    }
    this.renderOutputs(r);
    if (r.series) this.renderPlots(r);
    if (r.animation) this.anim.set(r.animation);
    this.renderCompare();
  }

  renderFailure(message) {
    const status = document.getElementById("result-status");
    status.classList.remove("stale");
    status.textContent = "";
    status.append(el("span", { class: "bad", text: "error" }), " " + message);
  }

  renderOutputs(r) {
    const tbody = document.querySelector("#outputs tbody");
    tbody.textContent = "";
    for (const o of r.outputs) {
      const prev = this.previousOutputs[o.name];
      const tr = el("tr", { "data-output": o.name, class: prev !== undefined && prev !== o.value ? "changed" : null },
        el("td", { text: o.label }), el("td", { class: "num", text: fmt(o.value) }), el("td", { text: o.unit }));
      tbody.append(tr);
      this.previousOutputs[o.name] = o.value;
    }
    clearTimeout(this.fade);  // what the last edit changed stays marked for a moment
    this.fade = setTimeout(() => { for (const tr of tbody.querySelectorAll("tr.changed")) tr.classList.remove("changed"); }, 2000);
  }

  renderPlots(r) {
    const s = r.series;
    const name = this.name();
    plot(document.getElementById("fig6"), [
      { x: s.t_ms, y: s.deflection_mm, name: "z − z0", line: { color: COLORS.z }, xaxis: "x", yaxis: "y" },
      ...["F_m", "F_e", "F_f", "F_c"].map((k) => ({ x: s.t_ms, y: s[k], name: { F_m: "F_m magnetic", F_e: "F_e elastic", F_f: "F_f fluidic", F_c: "F_c contact" }[k],
        line: { color: COLORS[k], width: 1.4 }, xaxis: "x2", yaxis: "y2" })),
    ], baseLayout(`Fig. 6 – flap dynamics at ${r.animation ? r.animation.frequency_Hz : ""} Hz`, {
      grid: { rows: 2, columns: 1, subplots: [["xy"], ["x2y2"]], roworder: "top to bottom" },
      yaxis: { title: { text: "z − z0 [mm]" } }, yaxis2: { title: { text: "force [mN]" }, range: s.force_range || undefined },
      xaxis: { matches: "x2", showticklabels: false }, xaxis2: { title: { text: "time in the steady period [ms]" } },
    }));
    const stall = r.stall_torque_mNm;
    plot(document.getElementById("fig7"), [
      { x: s.angle_deg, y: s.T_frozen_revolution, name: "one flap, eq. (10)", line: { color: "#1f77b4" } },
      { x: s.angle_deg, y: s.T_frozen_complete_revolution, name: "with dipole couples", line: { color: "#d62728", width: 1 } },
      { x: [0, 360], y: [-stall, -stall], name: `−stall torque ${fmt(stall, 3)} mN·m`, mode: "lines", line: { color: "#555", dash: "dot" } },
    ], baseLayout("Fig. 7 – MR torque, flap frozen at rest", {
      xaxis: { title: { text: "rotor angle [deg]" }, range: [0, 360] }, yaxis: { title: { text: "torque [mN·m]" } } }));
    plot(document.getElementById("fig8"), [
      { x: s.t_ms, y: s.T_frozen, name: "flap frozen", line: { color: "#888", dash: "dash" }, xaxis: "x", yaxis: "y" },
      { x: s.t_ms, y: s.T_paper, name: "flap moving, eq. (10)", line: { color: "#1f77b4" }, xaxis: "x", yaxis: "y" },
      { x: s.t_ms, y: s.T_complete, name: "with dipole couples", line: { color: "#d62728", width: 1 }, xaxis: "x", yaxis: "y" },
      { x: s.t_ms, y: s.P_abs, name: "absorbed power", line: { color: "#2ca02c" }, xaxis: "x2", yaxis: "y2" },
    ], baseLayout("Fig. 8 – MR torque and absorbed power, flap moving", {
      grid: { rows: 2, columns: 1, subplots: [["xy"], ["x2y2"]], roworder: "top to bottom" },
      yaxis: { title: { text: "torque [mN·m]" } }, yaxis2: { title: { text: "power [mW]" } },
      xaxis: { matches: "x2", showticklabels: false }, xaxis2: { title: { text: "time in the steady period [ms]" } },
    }));
    void name;
  }

  // ------------------------------------------------------------------ toolbar
  say(text, error = false) {
    this.msg.textContent = text;
    this.msg.classList.toggle("error", error);
  }

  async refreshDesignList() {
    const list = await api("/api/designs");
    for (const id of ["open-design", "compare-source", "console-design"]) {
      const sel = document.getElementById(id);
      const keep = sel.value;
      sel.textContent = "";
      if (id === "compare-source") sel.append(el("option", { value: "snapshot:", text: "the design as it is now (snapshot)" }));
      if (id === "console-design") sel.append(el("option", { value: "studio:", text: "the studio's design" }));
      const g1 = el("optgroup", { label: "bundled" }, ...list.bundled.map((b) => el("option", { value: `bundled:${b.name}`, text: b.name, title: b.description })));
      sel.append(g1);
      if (list.saved.length) sel.append(el("optgroup", { label: "saved in the data folder" },
        ...list.saved.map((s) => el("option", { value: `saved:${s.name}`, text: s.stem }))));
      if (keep) sel.value = keep;
    }
  }

  async open(kind, name) {
    try {
      const form = await api(`/api/design/${kind}/${encodeURIComponent(name)}`);
      this.setForm(form);
      this.say(`opened ${name}` + (form.notes && form.notes.length ? ` – ${form.notes.join(" ")}` : ""));
    } catch (err) { this.say(err.message, true); }
  }

  wireToolbar() {
    const sel = document.getElementById("open-design");
    sel.addEventListener("change", () => {
      const [kind, ...rest] = sel.value.split(":");
      this.open(kind, rest.join(":"));
    });
    document.getElementById("design-name").addEventListener("input", () => this.edited(null, DEBOUNCE_MS));
    document.getElementById("upload").addEventListener("change", (ev) => this.upload(ev.target));
    document.getElementById("save").addEventListener("click", () => this.save());
    for (const b of document.querySelectorAll("[data-export]")) b.addEventListener("click", () => this.export(b.dataset.export));
    document.getElementById("set-b").addEventListener("click", () => this.setB({ name: this.name(), values: this.values() }));
    document.getElementById("compare-load").addEventListener("click", () => this.loadB());
    document.getElementById("sweep-run").addEventListener("click", () => this.runSweep());
    document.getElementById("sweep-output").addEventListener("change", () => this.drawSweep());
    document.getElementById("anim-play").addEventListener("click", (ev) => {
      this.anim.playing = !this.anim.playing; ev.target.textContent = this.anim.playing ? "pause" : "play";
    });
    document.getElementById("anim-speed").addEventListener("change", (ev) => { this.anim.slow = Number(ev.target.value); });
  }

  async upload(input) {
    const file = input.files[0];
    input.value = "";
    if (!file) return;
    if (file.size > this.schema.limits.max_upload_bytes) {
      this.say(`${file.name}: ${file.size.toLocaleString()} bytes; a design file is at most ${this.schema.limits.max_upload_bytes.toLocaleString()} bytes`, true);
      return;
    }
    try {
      const form = await api("/api/design/upload", { body: await file.text(), headers: { "content-type": "application/toml", "x-filename": encodeURIComponent(file.name).slice(0, 200) } });
      this.setForm(form);
      this.say(`opened ${file.name}` + (form.notes.length ? ` – ${form.notes.join(" ")}` : ""));
    } catch (err) { this.say(err.message, true); }
  }

  async save() {
    try {
      const r = await api("/api/design/save", { json: { values: this.values(), name: this.name() } });
      this.say(`saved designs/${r.file} in the data folder`);
      await this.refreshDesignList();
    } catch (err) { this.say(err.message, true); }
  }

  async export(kind) {
    this.say(`making ${kind}…`);
    try {
      const r = await api("/api/export", { json: { values: this.values(), name: this.name(), kind } });
      download(r.url);
      this.say(`exports/${r.file}`);
    } catch (err) { this.say(err.message, true); }
  }

  // ------------------------------------------------------------------ compare
  async setB(b) {
    document.getElementById("compare-panel").open = true;
    try {
      const r = await api("/api/compare", { json: { a: { values: this.values(), name: this.name() }, b } });
      if (!r.b.valid || !r.b.result) throw new Error(Object.values(r.b.errors)[0] || r.b.general[0] || "B is not a valid design");
      this.b = { ...b, result: r.b.result };
      document.getElementById("compare-b-name").textContent = `(B = ${b.name})`;
      this.renderCompare();
    } catch (err) { this.say(err.message, true); }
  }

  async loadB() {
    const v = document.getElementById("compare-source").value;
    if (v === "snapshot:") return this.setB({ name: this.name() + " (B)", values: this.values() });
    const [kind, ...rest] = v.split(":");
    try {
      const form = await api(`/api/design/${kind}/${encodeURIComponent(rest.join(":"))}`);
      const values = Object.fromEntries(Object.entries(form.values).map(([p, t]) => [p, t.exact]));
      await this.setB({ name: form.name, values });
    } catch (err) { this.say(err.message, true); }
  }

  renderCompare() {
    if (!this.b || !this.result) return;
    const a = this.result, b = this.b.result;
    const tbody = document.querySelector("#compare-table tbody");
    tbody.textContent = "";
    const bv = Object.fromEntries(b.outputs.map((o) => [o.name, o.value]));
    for (const o of a.outputs) {
      const x = o.value, y = bv[o.name];
      const rel = x && y !== null && y !== undefined && x !== null ? `${(100 * (y - x) / Math.abs(x)).toFixed(1)} %` : "–";
      tbody.append(el("tr", {}, el("td", { text: o.label }), el("td", { class: "num", text: fmt(x) }),
                      el("td", { class: "num", text: fmt(y) }), el("td", { class: "num", text: rel }), el("td", { text: o.unit })));
    }
    if (a.series && b.series) {
      plot(document.getElementById("cmp-z"), [
        { x: a.series.t_ms, y: a.series.deflection_mm, name: "A: " + this.name(), line: { color: "#1f77b4" } },
        { x: b.series.t_ms, y: b.series.deflection_mm, name: "B: " + this.b.name, line: { color: "#d62728", dash: "dash" } },
      ], baseLayout("flap displacement z − z0", { xaxis: { title: { text: "time [ms]" } }, yaxis: { title: { text: "mm" } } }));
      plot(document.getElementById("cmp-t"), [
        { x: a.series.t_ms, y: a.series.T_paper, name: "A", line: { color: "#1f77b4" } },
        { x: b.series.t_ms, y: b.series.T_paper, name: "B", line: { color: "#d62728", dash: "dash" } },
      ], baseLayout("MR torque, flap moving", { xaxis: { title: { text: "time [ms]" } }, yaxis: { title: { text: "mN·m" } } }));
    }
  }

  // ------------------------------------------------------------------ sweep
  async runSweep() {
    const vary = [document.getElementById("sweep-vary").value.trim(), document.getElementById("sweep-vary2").value.trim()].filter(Boolean);
    const msg = document.getElementById("sweep-msg");
    const bar = document.getElementById("sweep-progress");
    const btn = document.getElementById("sweep-run");
    msg.textContent = ""; msg.classList.remove("error");
    try {
      const job = await api("/api/sweep", { json: { values: this.values(), name: this.name(), vary,
                                                    magnet_at_tip: document.getElementById("sweep-tip").checked } });
      this.sweepId = job.id;
      btn.disabled = true;
      bar.max = job.total; bar.value = job.done;
      msg.textContent = `0 / ${job.total} points`;
      const ws = new WebSocket(socketUrl(`/ws/sweep/${job.id}`));
      ws.onmessage = async (ev) => {
        const s = JSON.parse(ev.data);
        if (s.error) { msg.textContent = s.error; return; }
        bar.max = s.total; bar.value = s.done;
        msg.textContent = `${s.done} / ${s.total} points · ${s.state} · ${s.seconds} s`;
        if (s.status_counts) {
          const counts = Object.entries(s.status_counts).map(([k, n]) => `${n} ${k}`).join(", ");
          msg.textContent += ` · ${counts}`;
          const bad = Object.entries(s.status_counts).some(([k, n]) => k !== "ok" && n > 0);
          msg.classList.toggle("error", bad);
          if (s.first_invalid) msg.append(el("div", { class: "sweep-invalid", text: `first invalid point: ${s.first_invalid}` }));
        }
        if (s.state === "failed") { msg.textContent = s.error; btn.disabled = false; }
        if (s.state === "done") { btn.disabled = false; await this.fetchSweep(job.id); }
      };
      ws.onerror = () => { btn.disabled = false; };
      ws.onclose = () => { btn.disabled = false; };
    } catch (err) {
      msg.textContent = err.message;
      btn.disabled = false;
    }
  }

  async fetchSweep(id) {
    const r = await api(`/api/sweep/${id}`);
    this.sweep = r;
    const sel = document.getElementById("sweep-output");
    const keep = sel.value;
    sel.textContent = "";
    for (const o of r.curves.outputs) sel.append(el("option", { value: o.name, text: o.label }));
    if (keep) sel.value = keep;
    if (!sel.value) sel.value = r.curves.outputs[0].name;
    const a = document.getElementById("sweep-file");
    a.href = r.url; a.hidden = false; a.setAttribute("download", r.file);
    this.drawSweep();
  }

  drawSweep() {
    if (!this.sweep) return;
    const c = this.sweep.curves;
    const out = document.getElementById("sweep-output").value;
    const label = (c.outputs.find((o) => o.name === out) || {}).label || out;
    plot(document.getElementById("sweep-plot"), c.lines.map((ln, i) => ({
      x: c.x_values, y: ln[out], name: ln.label || this.sweep.design, mode: "lines+markers", marker: { size: 5 },
    })), baseLayout(`sweep of ${this.sweep.design}: ${this.sweep.vary.join(" × ")}`, {
      xaxis: { title: { text: c.x_label } }, yaxis: { title: { text: label } } }));
  }
}
