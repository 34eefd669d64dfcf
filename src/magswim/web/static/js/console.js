// The operator console: connect, drive, emergency stop, live telemetry beside the model, alarms, replay.
import { api, el, fmt, plot, baseLayout, socketUrl, Plotly } from "./api.js";

const WINDOW_POINTS = 3000;   // points kept per curve (a few minutes at 10 Hz)
const $ = (id) => document.getElementById(id);

export class Console {
  constructor(studio) {
    this.studio = studio;
    this.ws = null;
    this.status = { connected: false, state: "closed" };
    this.plotsReady = false;
    this.visible = false;
  }

  async init() {
    $("connect").addEventListener("click", () => this.connect());
    $("disconnect").addEventListener("click", () => this.disconnect());
    $("start").addEventListener("click", () => this.setRpm());
    $("stop").addEventListener("click", () => this.command("/api/console/stop"));
    $("estop").addEventListener("click", () => this.emergencyStop());
    $("drop-link").addEventListener("click", () => this.command("/api/console/drop-link", { seconds: Number($("drop-seconds").value) || 3 }));
    $("drop-seconds").addEventListener("input", () => { $("drop-label").textContent = $("drop-seconds").value || "3"; });
    $("rpm").addEventListener("input", () => { $("rpm-slider").value = $("rpm").value; });
    $("rpm-slider").addEventListener("input", () => { $("rpm").value = $("rpm-slider").value; });
    $("rpm").addEventListener("keydown", (ev) => { if (ev.key === "Enter") this.setRpm(); });
    $("replay-load").addEventListener("click", () => this.replay());
    document.addEventListener("keydown", (ev) => {
      if (ev.key === "Escape" && this.visible && this.status.connected) this.emergencyStop();
    });
    const st = await api("/api/console/state");
    this.apply(st);
    if (st.connected) this.openSocket();
  }

  shown() {
    this.visible = true;
    this.refreshReplays();
  }

  say(text, error = false) {
    const m = $("console-msg");
    m.textContent = text;
    m.classList.toggle("error", error);
  }

  async designForm() {
    const v = $("console-design").value || "studio:";
    if (v === "studio:") return { values: this.studio.values(), name: this.studio.name() };
    const [kind, ...rest] = v.split(":");
    const form = await api(`/api/design/${kind}/${encodeURIComponent(rest.join(":"))}`);
    return { name: form.name, values: Object.fromEntries(Object.entries(form.values).map(([p, t]) => [p, t.exact])) };
  }

  async connect() {
    this.say("connecting…");
    $("connect").disabled = true;
    try {
      const st = await api("/api/console/connect", { json: {
        transport: $("transport").value, design: await this.designForm(), speedup: Number($("speedup").value) || 1 } });
      this.resetPlots();
      this.apply(st);
      this.openSocket();
      this.say(`connected to ${st.transport}; logging to sessions/${st.log}`);
    } catch (err) {
      this.say(err.message, true);
      $("connect").disabled = false;
    }
  }

  async disconnect() {
    try { this.apply(await api("/api/console/disconnect", { json: {} })); this.say("disconnected (motor stopped)"); }
    catch (err) { this.say(err.message, true); }
    this.refreshReplays();
  }

  async setRpm() {
    const rpm = Number($("rpm").value);
    await this.command("/api/console/rpm", { rpm });
  }

  async command(path, json = {}) {
    try {
      const st = await api(path, { json });
      this.apply(st);
      this.say(st.note || "");
    } catch (err) { this.say(err.message, true); }
  }

  async emergencyStop() {
    $("estop").classList.add("pressed");
    await this.command("/api/console/emergency-stop");
  }

  openSocket() {
    if (this.ws) this.ws.close();
    const ws = new WebSocket(socketUrl("/ws/telemetry"));
    this.ws = ws;
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === "hello") { this.resetPlots(msg.history); this.apply(msg.status); }
      else if (msg.type === "telemetry") { this.extend(msg.rows); this.apply(msg.status); }
      else if (msg.type === "closed") { this.apply(msg.status); }
    };
    ws.onclose = () => { if (this.ws === ws) this.ws = null; };
  }

  // ------------------------------------------------------------------ showing the state
  apply(st) {
    this.status = st;
    const chip = $("link-state");
    chip.className = "link-state " + (st.state === "connected" ? "connected" : st.state === "link_lost" ? "lost" : "");
    chip.textContent = st.connected ? `${st.state.replace("_", " ")} · ${st.transport}` : "not connected";
    for (const id of ["disconnect", "start", "stop", "estop"]) $(id).disabled = !st.connected;
    $("sim-tools").hidden = !(st.connected && st.simulated);
    $("connect").disabled = false;
    if (st.max_rpm) {
      $("rpm").max = st.max_rpm; $("rpm-slider").max = st.max_rpm;
      $("rpm-limits").textContent = `0–${fmt(st.max_rpm)} rpm: the motor's limit (drive.max_frequency of ${st.design})`;
    }
    const t = st.latest, p = st.prediction;
    $("tm-state").textContent = st.connected ? `${st.state}${st.rtt_ms !== null && st.rtt_ms !== undefined ? ` · round trip ${fmt(st.rtt_ms, 2)} ms` : ""}` : "not connected";
    $("tm-rpm").textContent = t ? `${fmt(t.rpm_command)} / ${fmt(t.rpm_measured)} rpm` : "–";
    $("tm-battery").textContent = t ? `${t.battery_V.toFixed(3)} V` : "–";
    $("tm-soc").textContent = t ? `${(100 * t.state_of_charge).toFixed(2)} %` : "–";
    $("tm-current").textContent = t ? `${fmt(t.motor_current_mA)} mA` : "–";
    $("tm-radio").textContent = t ? `${fmt(t.rssi_dBm, 3)} dBm / ${(100 * t.packet_loss).toFixed(1)} %` : "–";
    $("tm-flags").textContent = t ? (t.flag_names.length ? t.flag_names.join(", ") : "none") : "–";
    $("pr-rpm").textContent = p ? `steady ${fmt(p.steady_rpm)} rpm${p.stalls ? " (stalls)" : ""}` : "–";
    $("pr-endurance").textContent = p && p.endurance_s !== null ? `endurance ${fmt(p.endurance_s / 60, 3)} min` : "–";
    $("pr-current").textContent = p ? `${fmt(p.motor_current_mA)} mA` : "–";
    $("pr-thrust").textContent = p && p.thrust_N !== null ? `${fmt(p.thrust_N * 1e3)} mN` : "–";
    $("pr-power").textContent = p ? `${fmt(p.absorbed_power_W * 1e3)} mW` : "–";
    $("pr-torque").textContent = p ? `${fmt(p.mean_load_torque_Nm * 1e3, 3)} mean / ${fmt(p.peak_load_torque_Nm * 1e3, 3)} peak mN·m` : "–";
    $("pr-torque").title = p && p.peak_exceeds_stall_torque ? "the peak load torque is above the motor's stall torque" : "";
    $("pr-speed").textContent = p ? (p.speed_m_per_s === null ? "needs body.drag_coefficient" : `${fmt(p.speed_m_per_s * 1e3)} mm/s`) : "–";
    const list = $("alarms");
    list.textContent = "";
    for (const a of st.alarms || []) list.append(el("li", { class: a.level, "data-code": a.code, text: a.text }));
  }

  // ------------------------------------------------------------------ plots
  layout(title, ytitle, extra = {}) {
    return baseLayout(title, { legend: { orientation: "h", y: 1.18, x: 0.35, font: { size: 10 } },
      xaxis: { title: { text: "time since connecting [s]" } }, yaxis: { title: { text: ytitle } }, ...extra,
      margin: { l: 56, r: 50, t: 30, b: 40 } });
  }

  resetPlots(history = []) {
    this.lastT = history.length ? history[history.length - 1].t : undefined;
    const col = (k) => history.map((r) => r[k]);
    const t = col("t");
    plot($("plot-rpm"), [
      { x: t, y: col("rpm_command"), name: "command", line: { color: "#888", dash: "dash", shape: "hv" } },
      { x: t, y: col("rpm_measured"), name: "measured", line: { color: "#1f77b4" } },
      { x: t, y: col("model_rpm"), name: "model (steady)", line: { color: "#d62728", dash: "dot" } },
    ], this.layout("spindle speed", "rpm"));
    plot($("plot-battery"), [
      { x: t, y: col("battery_V"), name: "battery [V]", line: { color: "#2ca02c" } },
      { x: t, y: history.map((r) => 100 * r.state_of_charge), name: "state of charge [%]", yaxis: "y2", line: { color: "#9467bd" } },
    ], this.layout("battery", "V", { yaxis2: { title: { text: "%" }, overlaying: "y", side: "right" } }));
    plot($("plot-current"), [
      { x: t, y: col("motor_current_mA"), name: "measured", line: { color: "#ff7f0e" } },
      { x: t, y: col("model_current_mA"), name: "model", line: { color: "#d62728", dash: "dot" } },
    ], this.layout("motor current", "mA"));
    this.plotsReady = !!Plotly;
  }

  extend(rows) {
    if (!this.plotsReady || !rows.length) return;
    if (this.lastT !== undefined && rows[0].t - this.lastT > 1.0) {  // an outage shows as a gap, not a line
      rows = [{ t: this.lastT + 0.001, state_of_charge: null }, ...rows];
    }
    this.lastT = rows[rows.length - 1].t;
    const col = (k) => rows.map((r) => (r[k] === undefined ? null : r[k]));
    const t = col("t");
    Plotly.extendTraces($("plot-rpm"), { x: [t, t, t], y: [col("rpm_command"), col("rpm_measured"), col("model_rpm")] }, [0, 1, 2], WINDOW_POINTS);
    Plotly.extendTraces($("plot-battery"), { x: [t, t], y: [col("battery_V"), rows.map((r) => (r.state_of_charge === null ? null : 100 * r.state_of_charge))] }, [0, 1], WINDOW_POINTS);
    Plotly.extendTraces($("plot-current"), { x: [t, t], y: [col("motor_current_mA"), col("model_current_mA")] }, [0, 1], WINDOW_POINTS);
  }

  // ------------------------------------------------------------------ replay
  async refreshReplays() {
    try {
      const r = await api("/api/sessions");
      const sel = $("replay-list");
      const keep = sel.value;
      sel.textContent = "";
      for (const f of r.files) sel.append(el("option", { value: f.name, text: `${f.stem} (${(f.bytes / 1024).toFixed(0)} kB)` }));
      if (keep) sel.value = keep;
    } catch (_) { /* the list waits for the next look */ }
  }

  async replay() {
    const name = $("replay-list").value;
    if (!name) return;
    try {
      const r = await api(`/api/replay/${encodeURIComponent(name)}`);
      $("replay-summary").textContent = r.summary;
      const a = $("replay-file"); a.href = r.url; a.hidden = false; a.setAttribute("download", r.file);
      const s = r.series;
      const cmds = r.commands;
      plot($("replay-plot"), [
        { x: s.t, y: s.rpm_measured, name: "rpm measured", line: { color: "#1f77b4" } },
        { x: s.t, y: s.rpm_command, name: "rpm command", line: { color: "#888", dash: "dash", shape: "hv" } },
        { x: s.t, y: s.battery_V, name: "battery [V]", yaxis: "y2", line: { color: "#2ca02c" } },
        { x: cmds.map((c) => c.t), y: cmds.map((c) => c.rpm || 0), name: "commands", mode: "markers", text: cmds.map((c) => `${c.name}${c.ok === false ? " (refused)" : c.ok === null ? " (no answer)" : ""}`),
          marker: { symbol: "triangle-down", size: 9, color: "#d62728" } },
      ], baseLayout(`replay of ${r.file}`, { xaxis: { title: { text: "time in the session [s]" } }, yaxis: { title: { text: "rpm" } },
        yaxis2: { title: { text: "V" }, overlaying: "y", side: "right" } }));
    } catch (err) { $("replay-summary").textContent = err.message; }
  }
}
