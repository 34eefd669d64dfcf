// Talking to the server: JSON in, JSON out; every error is {"error": message}.

export class ApiError extends Error {
  constructor(message, status) { super(message); this.status = status; }
}

export async function api(path, { json, body, headers = {}, signal, method } = {}) {
  const init = { method: method || (json !== undefined || body !== undefined ? "POST" : "GET"), headers: { ...headers }, signal,
                 credentials: "same-origin" };
  if (json !== undefined) {
    init.headers["content-type"] = "application/json";
    init.body = JSON.stringify(json);
  } else if (body !== undefined) {
    init.body = body;
  }
  let res;
  try {
    res = await fetch(path, init);
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError("the app's server does not answer (is `magswim app` still running?)", 0);
  }
  let data = null;
  try { data = await res.json(); } catch (_) { data = null; }
  if (!res.ok) throw new ApiError((data && data.error) || `request failed (${res.status})`, res.status);
  return data;
}

export function socketUrl(path) {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  return `${proto}//${location.host}${path}`;
}

export function fmt(v, digits = 4) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (typeof v !== "number") return String(v);
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e6 || a < 1e-3) return v.toExponential(digits - 1);
  return Number(v.toPrecision(digits)).toString();
}

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c);
  return e;
}

export function download(url) {
  const a = el("a", { href: url, download: "" });
  document.body.append(a);
  a.click();
  a.remove();
}

// Plotly is loaded by a classic script tag from the app itself (no CDN); it may be missing.
export const Plotly = window.Plotly || null;

export const PLOT_CONFIG = { displaylogo: false, responsive: true,
  modeBarButtonsToRemove: ["lasso2d", "select2d", "toggleSpikelines"] };

export function baseLayout(title, extra = {}) {
  return {
    title: { text: title, font: { size: 13 }, x: 0.02, xanchor: "left" },
    margin: { l: 58, r: 12, t: 34, b: 100 }, font: { size: 11 },
    legend: { orientation: "h", y: -0.2, yanchor: "top", x: 0, font: { size: 10 } },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff", ...extra,
  };
}

export function plot(div, traces, layout) {
  if (!Plotly) {
    div.textContent = "plots need plotly.js, which the app serves from the Python plotly package (pip install plotly)";
    return;
  }
  Plotly.react(div, traces, layout, PLOT_CONFIG);
}
