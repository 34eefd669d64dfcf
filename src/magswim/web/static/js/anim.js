// The flap beating, drawn on a canvas from the steady time series (the geometry of
// magswim.viz.animation: a side view with the midline of eq. (1), and an end view of the rotor).

const C = { flap: "#8c6d31", flapSec: "#c7a76c", magnet: "#d62728", rotorMag: "#1f77b4", wall: "#4d4d4d",
            band: "#d9d9d9", rotor: "#ebebeb", rotorEdge: "#666", text: "#333" };

export class FlapAnimation {
  constructor(canvas, note) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.note = note;
    this.data = null;
    this.playing = true;
    this.slow = 0.05;
    this.simT = 0;
    this.last = null;
    const ratio = window.devicePixelRatio || 1;
    this.ratio = ratio;
    this.w = canvas.width; this.h = canvas.height;
    canvas.width = this.w * ratio; canvas.height = this.h * ratio;
    this.ctx.scale(ratio, ratio);
    requestAnimationFrame((t) => this.tick(t));
  }

  set(data) { this.data = data; this.draw(); }

  tick(now) {
    if (this.last !== null && this.playing) this.simT += (now - this.last) * this.slow;
    this.last = now;
    if (this.playing) this.draw();
    requestAnimationFrame((t) => this.tick(t));
  }

  frame() {
    const d = this.data;
    const n = d.t_ms.length;
    const dt = d.t_ms[1] - d.t_ms[0];
    const total = dt * n;
    return Math.min(n - 1, Math.floor((this.simT % total) / dt));
  }

  draw() {
    const ctx = this.ctx, d = this.data;
    ctx.clearRect(0, 0, this.w, this.h);
    if (!d) {
      ctx.fillStyle = C.text; ctx.font = "13px sans-serif";
      ctx.fillText("the animation appears when the design solves", 20, 40);
      return;
    }
    const i = this.frame();
    const z = d.z_mm[i], ph = d.phase[i];
    const m = d.magnet, r = d.rotor;
    const zmax = Math.max(...d.z_mm, d.z0_mm) + 3;
    const wallZ = d.z0_mm - m.thickness_mm / 2;
    const zmin = -(r.magnet_radius_mm + m.thickness_mm) - 1;
    // ---------------------------------------------------------------- side view
    const side = { x: 8, y: 26, w: this.w * 0.62 - 16, h: this.h - 36 };
    const xr = [-2, d.length_mm + 3];
    const s1 = Math.min(side.w / (xr[1] - xr[0]), side.h / (zmax - zmin));
    const X = (x) => side.x + (x - xr[0]) * s1;
    const Z = (zz) => side.y + (zmax - zz) * s1;
    this.title(ctx, "side view", side.x, 14);
    ctx.fillStyle = C.band; ctx.fillRect(X(xr[0]), Z(wallZ), (xr[1] - xr[0]) * s1, 0.6 * s1);
    this.line(ctx, X(xr[0]), Z(wallZ), X(xr[1]), Z(wallZ), C.wall, 1.2);
    const rt = r.thickness_mm;
    ctx.fillStyle = C.rotor; ctx.strokeStyle = C.rotorEdge; ctx.lineWidth = 1;
    ctx.fillRect(X(d.lambda_mm - rt / 2), Z(r.radius_mm), rt * s1, 2 * r.radius_mm * s1);
    ctx.strokeRect(X(d.lambda_mm - rt / 2), Z(r.radius_mm), rt * s1, 2 * r.radius_mm * s1);
    for (let k = 0; k < r.n_magnets; k++) {
      const ang = ph + 2 * Math.PI * k / r.n_magnets;
      const y = -r.magnet_radius_mm * Math.sin(ang), zk = r.magnet_radius_mm * Math.cos(ang);
      const hh = m.thickness_mm * Math.abs(Math.cos(ang)) + m.length_mm * Math.abs(Math.sin(ang));
      ctx.globalAlpha = y <= 0 ? 1 : 0.35;
      this.rect(ctx, X(d.lambda_mm), Z(zk), m.width_mm * s1, hh * s1, 0, C.rotorMag);
      ctx.globalAlpha = 1;
    }
    this.line(ctx, X(-2), Z(d.z0_mm), X(0), Z(d.z0_mm), "#333", 5);
    ctx.strokeStyle = C.flap; ctx.lineWidth = Math.max(2.5, 0.9 * s1); ctx.lineCap = "round";
    ctx.beginPath();
    d.x_mm.forEach((x, j) => { const px = X(x), pz = Z(d.midline_z_mm[i][j]); j ? ctx.lineTo(px, pz) : ctx.moveTo(px, pz); });
    ctx.stroke(); ctx.lineCap = "butt";
    this.rect(ctx, X(d.lambda_mm), Z(z), m.length_mm * s1, m.thickness_mm * s1, 0, C.magnet);
    // ---------------------------------------------------------------- end view
    const end = { x: this.w * 0.62 + 4, y: 26, w: this.w * 0.38 - 12, h: this.h - 36 };
    const lim = Math.max(r.magnet_radius_mm + m.thickness_mm + 1, d.flap.width_mm / 2 + 1);
    const s2 = Math.min(end.w / (2 * lim), end.h / (zmax + lim));
    const cx = end.x + end.w / 2;
    const Y2 = (y) => cx + y * s2;
    const Z2 = (zz) => end.y + (zmax - zz) * s2;
    this.title(ctx, "end view: rotor turning about x", end.x, 14);
    ctx.fillStyle = C.band; ctx.fillRect(Y2(-lim), Z2(wallZ), 2 * lim * s2, 0.6 * s2);
    this.line(ctx, Y2(-lim), Z2(wallZ), Y2(lim), Z2(wallZ), C.wall, 1.2);
    ctx.fillStyle = C.rotor; ctx.strokeStyle = C.rotorEdge;
    ctx.beginPath(); ctx.arc(Y2(0), Z2(0), r.radius_mm * s2, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    for (let k = 0; k < r.n_magnets; k++) {
      const ang = ph + 2 * Math.PI * k / r.n_magnets;
      const y = -r.magnet_radius_mm * Math.sin(ang), zk = r.magnet_radius_mm * Math.cos(ang);
      this.rect(ctx, Y2(y), Z2(zk), m.length_mm * s2, m.thickness_mm * s2, -ang, C.rotorMag);
      // dipole direction (radially outward for +1)
      const sg = r.signs[k] || 1, ux = -Math.sin(ang) * sg, uz = Math.cos(ang) * sg, L = 0.6 * m.thickness_mm;
      this.arrow(ctx, Y2(y - L * ux), Z2(zk - L * uz), Y2(y + L * ux), Z2(zk + L * uz));
    }
    this.rect(ctx, Y2(0), Z2(z), d.flap.width_mm * s2, d.flap.thickness_mm * s2, 0, C.flapSec);
    this.rect(ctx, Y2(0), Z2(z), m.width_mm * s2, m.thickness_mm * s2, 0, C.magnet);
    this.arrow(ctx, Y2(0), Z2(z + 0.6 * m.thickness_mm), Y2(0), Z2(z - 0.6 * m.thickness_mm));
    if (this.note) {
      this.note.textContent = `f = ${d.frequency_Hz} Hz, t = ${d.t_ms[i].toFixed(1)} ms, z - z0 = ${(z - d.z0_mm).toFixed(2)} mm`;
    }
  }

  title(ctx, text, x, y) { ctx.fillStyle = C.text; ctx.font = "12px sans-serif"; ctx.fillText(text, x, y); }
  line(ctx, x1, y1, x2, y2, color, w) {
    ctx.strokeStyle = color; ctx.lineWidth = w; ctx.beginPath(); ctx.moveTo(x1, y1); ctx.lineTo(x2, y2); ctx.stroke();
  }
  rect(ctx, cx, cy, w, h, angle, fill) {
    ctx.save(); ctx.translate(cx, cy); if (angle) ctx.rotate(angle);
    ctx.fillStyle = fill; ctx.fillRect(-w / 2, -h / 2, w, h);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 0.6; ctx.strokeRect(-w / 2, -h / 2, w, h);
    ctx.restore();
  }
  arrow(ctx, x1, y1, x2, y2) {
    const a = Math.atan2(y2 - y1, x2 - x1), hl = 4;
    ctx.strokeStyle = "#fff"; ctx.fillStyle = "#fff"; ctx.lineWidth = 1.2;
    ctx.beginPath(); ctx.moveTo(x1, y1); ctx.lineTo(x2, y2); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(x2, y2);
    ctx.lineTo(x2 - hl * Math.cos(a - 0.5), y2 - hl * Math.sin(a - 0.5));
    ctx.lineTo(x2 - hl * Math.cos(a + 0.5), y2 - hl * Math.sin(a + 0.5)); ctx.closePath(); ctx.fill();
  }
}
