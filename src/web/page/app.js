// hubwatch control room: farm, hub and alarms views fed by Server-Sent Events from
// `hubwatch fleet serve`. No library, nothing from outside this server. Every render of the
// farm is measured with the Performance API (window.hubwatch.renders, ms).
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const LIGHTS = {
    green: ["●", "GREEN"], yellow: ["▲", "YELLOW"], red: ["■", "RED"],
    invalid: ["◆", "INVALID"], nodata: ["○", "NO DATA"], unknown: ["○", "NO DATA"],
  };
  const STATES = { alive: "● alive", stale: "◐ stale", gone: "✕ gone" };
  const RANK = { red: 4, yellow: 3, invalid: 2, nodata: 1, green: 0 };
  const OFFLINE_MS = 5000;
  const hw = { renders: [], scripts: [], farm: null, alarms: [], hub: null, connected: false, updates: 0 };
  window.hubwatch = hw;
  let lastMsg = 0, view = "farm", hubKey = null, hubFetching = false;
  const tiles = new Map();

  function lightHtml(l) {
    const [sym, word] = LIGHTS[l] || LIGHTS.nodata;
    return `<span class="light l-${LIGHTS[l] ? l : "nodata"}" data-light="${l}">${sym} ${word}</span>`;
  }
  function esc(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
  }
  function fmtAge(s) {
    if (s == null) return "–";
    if (s < 60) return s.toFixed(s < 10 ? 1 : 0) + " s";
    if (s < 3600) return (s / 60).toFixed(1) + " min";
    return (s / 3600).toFixed(1) + " h";
  }
  function fmtTime(ms) {
    const d = new Date(ms);
    return d.toLocaleTimeString([], { hour12: false });
  }
  function mm(m) { return m == null ? "–" : (m * 1000).toFixed(2) + " mm"; }
  const offline = () => !hw.connected && Date.now() - lastMsg > OFFLINE_MS;

  // ---------- operator ----------
  const op = $("operator");
  op.value = localStorage.getItem("hubwatch.operator") || "operator";
  op.addEventListener("change", () => localStorage.setItem("hubwatch.operator", op.value.trim() || "operator"));

  // ---------- farm ----------
  function tileFor(h) {
    let t = tiles.get(h.id);
    if (t) return t;
    const a = document.createElement("a");
    a.className = "tile";
    a.setAttribute("role", "listitem");
    a.href = "#/hub/" + h.id;
    a.dataset.id = h.id;
    a.innerHTML =
      `<div class="name"><span class="site">${esc(h.site)}/</span>${esc(h.hub)}</div>` +
      `<div class="row"><span class="badge st"></span><span class="lt"></span></div>` +
      `<div class="row"><span class="alarms-n"></span><span class="peak muted"></span></div>` +
      `<svg viewBox="0 0 60 20" preserveAspectRatio="none" aria-hidden="true"><polyline points=""/></svg>`;
    t = { el: a, st: a.querySelector(".st"), lt: a.querySelector(".lt"), al: a.querySelector(".alarms-n"),
          pk: a.querySelector(".peak"), pl: a.querySelector("polyline"), key: {} };
    tiles.set(h.id, t);
    return t;
  }
  function set(t, k, v, f) { if (t.key[k] !== v) { t.key[k] = v; f(v); } }
  function spark(vals) {
    if (!vals.length) return "";
    const max = Math.max(...vals, 1e-9);
    const n = vals.length, dx = n > 1 ? 60 / (n - 1) : 0;
    let s = "";
    for (let i = 0; i < n; i++) s += (i * dx).toFixed(1) + "," + (19 - (vals[i] / max) * 18).toFixed(1) + " ";
    return s;
  }
  function keep(h) {
    const f = $("filter").value.trim().toLowerCase();
    if (f && !h.id.toLowerCase().includes(f)) return false;
    switch ($("state-filter").value) {
      case "alive": case "stale": case "gone": return h.state === $("state-filter").value;
      case "red": return h.worst === "red";
      case "yellow": return h.worst === "red" || h.worst === "yellow";
      case "nodata": return h.worst === "nodata";
      case "alarms": return h.open_alarms > 0;
    }
    return true;
  }
  const SORTS = {
    name: (a, b) => a.id.localeCompare(b.id),
    severity: (a, b) => (RANK[b.worst] - RANK[a.worst]) || (b.open_alarms - a.open_alarms) || a.id.localeCompare(b.id),
    alarms: (a, b) => (b.open_alarms - a.open_alarms) || a.id.localeCompare(b.id),
    peak: (a, b) => ((b.peak_m || 0) - (a.peak_m || 0)) || a.id.localeCompare(b.id),
  };
  function renderFarm() {
    const f = hw.farm;
    if (!f) return;
    performance.mark("hw-render-start");
    const off = offline();
    const list = f.hubs.filter(keep).sort(SORTS[$("sort").value] || SORTS.name);
    const grid = $("tiles");
    const want = new Set(list.map((h) => h.id));
    for (const [id, t] of tiles) if (!want.has(id) && t.el.parentNode) t.el.remove();
    let prev = null;
    for (const h of list) {
      const t = tileFor(h);
      const worst = off ? "nodata" : h.worst;
      const state = off ? "stale" : h.state;
      set(t, "cls", `tile w-${worst} s-${state}`, (v) => (t.el.className = v));
      set(t, "state", state, (v) => { t.st.className = "badge st s-" + v; t.st.textContent = STATES[v] || v; t.el.dataset.state = v; });
      set(t, "worst", worst, (v) => { t.lt.innerHTML = lightHtml(v); t.el.dataset.worst = v; });
      const al = h.open_alarms ? `⚠ ${h.open_alarms} open` + (h.unacked ? ` (${h.unacked} new)` : "") : "no open alarms";
      set(t, "al", al, (v) => { t.al.textContent = v; t.al.classList.toggle("some", h.open_alarms > 0); });
      set(t, "pk", h.peak_m, (v) => (t.pk.textContent = "peak " + mm(v)));
      set(t, "sp", h.spark.join(","), () => t.pl.setAttribute("points", spark(h.spark)));
      set(t, "title", `${h.id}: ${state}, worst light ${LIGHTS[worst][1]}, ${al}`, (v) => (t.el.title = v));
      const next = prev ? prev.nextSibling : grid.firstChild;
      if (next !== t.el) grid.insertBefore(t.el, next);
      prev = t.el;
    }
    $("farm-empty").hidden = f.hubs.length > 0;
    $("shown").textContent = `${list.length} of ${f.hubs.length} shown`;
    performance.mark("hw-render-dom");
    void grid.offsetHeight; // style and layout inside the measurement
    performance.mark("hw-render-end");
    const m = performance.measure("hw-render-farm", "hw-render-start", "hw-render-end");
    const js = performance.measure("hw-render-farm-js", "hw-render-start", "hw-render-dom");
    hw.renders.push(m.duration);
    hw.scripts.push(js.duration);
    if (hw.renders.length > 2000) { hw.renders.shift(); hw.scripts.shift(); }
    performance.clearMarks(); performance.clearMeasures();
  }
  function renderSummary() {
    const f = hw.farm;
    if (!f) return;
    const n = f.hubs.length;
    $("summary").textContent = `${n} hubs · ${f.alive} alive · ${f.stale} stale · ${f.gone} gone · ` +
      `${f.open_alarms} open alarms (${f.unacked} not acknowledged)` + (offline() ? " · NO CONNECTION" : "");
    $("nav-alarm-count").textContent = f.open_alarms ? `(${f.open_alarms})` : "";
    document.title = f.open_alarms
      ? `(${f.open_alarms}) ${f.open_alarms} open alarm${f.open_alarms === 1 ? "" : "s"} — hubwatch control room`
      : "hubwatch control room — no open alarms";
  }

  // ---------- alarms ----------
  function ackCell(a) {
    if (a.acked) return `<span class="acked" data-acked="1">✓ acknowledged by ${esc(a.acked_by || "?")}` +
      (a.acked_unix_ms ? ` at ${fmtTime(a.acked_unix_ms)}` : "") + `</span>`;
    return `<button class="ack" data-hub="${esc(a.hub)}" data-run="${esc(a.run_ns)}" data-seq="${a.seq}">acknowledge</button>`;
  }
  function alarmRow(a, withHub) {
    const sev = ["info", "warning", "critical"][a.severity] || a.severity;
    const id = `${a.hub}|${a.run_ns}|${a.seq}`;
    return `<tr tabindex="-1" data-alarm="${esc(id)}" data-hub="${esc(a.hub)}" data-acked="${a.acked ? 1 : 0}" data-open="${a.open ? 1 : 0}">` +
      `<td title="received ${fmtAge(a.age_s)} before the last update">${fmtTime(a.t_unix_ms)}</td>` +
      (withHub ? `<td><a href="#/hub/${esc(a.hub)}">${esc(a.hub)}</a></td>` : "") +
      `<td class="sev-${a.severity}">${a.severity >= 2 ? "■" : a.severity === 1 ? "▲" : "●"} ${sev}</td>` +
      `<td>${esc(a.kind)}: ${esc(a.text)}</td>` +
      `<td class="${a.open ? "st-open" : "st-closed"}">${a.open ? "OPEN" : "closed"}</td>` +
      `<td>${ackCell(a)}</td></tr>`;
  }
  function renderAlarms() {
    const fl = $("alarm-filter").value;
    const list = hw.alarms.filter((a) => fl === "all" || (a.open && (fl === "open" || !a.acked)));
    const focused = document.activeElement && document.activeElement.closest && document.activeElement.closest("tr");
    const fid = focused && focused.dataset.alarm;
    $("alarms").tBodies[0].innerHTML = list.map((a) => alarmRow(a, true)).join("");
    $("alarms-empty").hidden = list.length > 0;
    $("alarms-shown").textContent = `${list.length} of ${hw.alarms.length} shown, newest first`;
    if (fid) { const r = document.querySelector(`#alarms tr[data-alarm="${CSS.escape(fid)}"]`); if (r) r.focus(); }
  }
  async function ack(btn) {
    const by = encodeURIComponent(op.value.trim() || "operator");
    const [site, hub] = btn.dataset.hub.split("/");
    btn.disabled = true; btn.textContent = "acknowledging…";
    try {
      const r = await fetch(`/api/hubs/${site}/${hub}/alarms/${btn.dataset.run}/${btn.dataset.seq}/ack?by=${by}`, { method: "POST" });
      if (!r.ok) throw new Error(await r.text());
      btn.textContent = "sent";
    } catch (e) {
      btn.disabled = false; btn.textContent = "acknowledge (failed: " + e.message.trim() + ")";
    }
  }
  document.addEventListener("click", (e) => {
    const b = e.target.closest && e.target.closest("button.ack");
    if (b) ack(b);
  });

  // ---------- hub ----------
  function drawChart(hist) {
    const c = $("tip-chart");
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); }
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const fs = parseFloat(getComputedStyle(document.documentElement).fontSize) * 0.75;
    g.font = `${fs}px system-ui, sans-serif`;
    const span = Math.max(60, ...hist.map((p) => p.ago_s));
    const ymax = Math.max(1e-6, ...hist.map((p) => p.peak_m)) * 1.1 * 1000;
    const digits = ymax >= 100 ? 0 : ymax >= 10 ? 1 : 2;
    const label = (v) => v.toFixed(digits) + " mm";
    const L = g.measureText(label(ymax)).width + fs, B = fs * 1.8, T = fs * 0.6, R = fs * 1.6;
    const X = (ago) => L + (1 - ago / span) * (w - L - R);
    const Y = (v) => T + (1 - v / ymax) * (h - T - B);
    g.strokeStyle = "#2d343d"; g.fillStyle = "#9aa3ad"; g.lineWidth = 1;
    for (let i = 0; i <= 4; i++) {
      const v = (ymax * i) / 4, y = Y(v);
      g.beginPath(); g.moveTo(L, y); g.lineTo(w - R, y); g.stroke();
      g.textAlign = "right"; g.textBaseline = "middle"; g.fillText(label(v), L - 4, y);
    }
    const step = span > 240 ? 60 : 30;
    for (let a = 0; a <= span; a += step) {
      const x = X(a);
      g.beginPath(); g.moveTo(x, T); g.lineTo(x, h - B); g.stroke();
      g.textAlign = "center"; g.textBaseline = "top"; g.fillText(a === 0 ? "now" : `−${a} s`, x, h - B + 3);
    }
    if (!hist.length) { g.textAlign = "center"; g.fillText("no data: no tip window received", w / 2, h / 2); return; }
    const line = (key, color, dash) => {
      g.strokeStyle = color; g.lineWidth = 2; g.setLineDash(dash); g.beginPath();
      hist.forEach((p, i) => { const x = X(p.ago_s), y = Y(p[key] * 1000); i ? g.lineTo(x, y) : g.moveTo(x, y); });
      g.stroke(); g.setLineDash([]);
    };
    line("peak_m", "#e69f00", []);
    line("rms_m", "#56b4e9", [6, 4]);
  }
  function renderHub(d) {
    hw.hub = d;
    const off = offline();
    $("hub-title").textContent = d.id;
    const st = off ? "stale" : d.state;
    $("hub-state").className = "badge s-" + st; $("hub-state").textContent = STATES[st];
    $("hub-state").dataset.state = st;
    $("hub-worst").innerHTML = "worst " + lightHtml(off ? "nodata" : d.worst);
    $("hub-age").textContent = `last heard ${fmtAge(d.age_s)} ago · ${d.alarms_received} alarms received`;
    $("bolts").tBodies[0].innerHTML = d.bolts.map((b) =>
      `<tr data-bolt="${b.bolt}"><td>${lightHtml(off ? "nodata" : b.light)}</td><td>${b.bolt}</td>` +
      `<td>${b.light === "nodata" ? "–" : b.torque_ftlb.toFixed(1) + (b.torque_lo_ftlb || b.torque_hi_ftlb ? ` [${b.torque_lo_ftlb.toFixed(1)}, ${b.torque_hi_ftlb.toFixed(1)}]` : " [interval not sent]")}</td>` +
      `<td>${fmtAge(b.age_s)}</td><td class="hist">${b.history.slice(0, 8).map((x) =>
        `<span title="${fmtAge(x.ago_s)} ago, ${x.torque_ftlb} ft·lbf">${lightHtml(x.light)}</span>`).join("")}</td></tr>`).join("");
    $("bolts-empty").hidden = d.bolts.length > 0;
    $("procs").tBodies[0].innerHTML = d.processes.map((p) =>
      `<tr><td>${esc(p.name)}</td><td>${p.stale ? "▲ stale input" : "● ok"}</td><td>${p.pid}</td><td>${p.restarts}</td>` +
      `<td>${p.received}</td><td>${p.published}</td><td>${p.dropped}</td><td>${p.invalid}</td><td>${p.p50_us}</td><td>${p.p99_us}</td></tr>`).join("");
    $("procs-empty").hidden = d.processes.length > 0;
    $("hub-alarms").tBodies[0].innerHTML = d.alarms.map((a) => alarmRow(a, false).replace(/<td><a href[^]*?<\/td>/, "")).join("");
    $("hub-alarms-empty").hidden = d.alarms.length > 0;
    $("tip-span").textContent = Math.max(1, Math.round(Math.max(0, ...d.tip_history.map((p) => p.ago_s)) / 60));
    $("tip-now").textContent = d.tip ? `window now: peak |x| ${mm(Math.abs(d.tip.peak_m))}, RMS ${mm(d.tip.rms_m)}, σ ${mm(d.tip.sigma_m)}, ${d.tip.samples} samples` : "no data";
    drawChart(d.tip_history);
  }
  async function refreshHub() {
    if (view !== "hub" || !hubKey || hubFetching) return;
    hubFetching = true;
    try {
      const r = await fetch("/api/hubs/" + hubKey);
      if (r.ok) renderHub(await r.json());
      else $("hub-age").textContent = "no data: " + (await r.text());
    } catch (e) { /* the connection banner says it */ }
    hubFetching = false;
  }
  $("raw-form").addEventListener("submit", async (e) => {
    e.preventDefault();
    const s = $("raw-seconds").value, sensor = $("raw-sensor").value;
    const st = $("raw-status");
    st.textContent = `asking ${hubKey} for the last ${s} s…`;
    try {
      const r = await fetch(`/api/hubs/${hubKey}/raw?seconds=${encodeURIComponent(s)}&sensor=${encodeURIComponent(sensor)}`);
      if (!r.ok) throw new Error(await r.text());
      const blob = await r.blob();
      const cd = r.headers.get("content-disposition") || "";
      const name = (cd.match(/filename="([^"]+)"/) || [])[1] || "raw.mcap";
      const a = document.createElement("a");
      a.href = URL.createObjectURL(blob); a.download = name;
      document.body.appendChild(a); a.click(); a.remove();
      setTimeout(() => URL.revokeObjectURL(a.href), 60000);
      st.textContent = `saved ${name} (${blob.size} bytes)`;
    } catch (err) { st.textContent = "failed: " + err.message.trim(); }
  });

  // ---------- routing and keys ----------
  function route() {
    const h = location.hash.replace(/^#\/?/, "");
    const parts = h.split("/");
    view = parts[0] === "hub" && parts.length >= 3 ? "hub" : parts[0] === "alarms" ? "alarms" : "farm";
    hubKey = view === "hub" ? parts[1] + "/" + parts[2] : null;
    $("view-farm").hidden = view !== "farm";
    $("view-hub").hidden = view !== "hub";
    $("view-alarms").hidden = view !== "alarms";
    $("nav-farm").classList.toggle("active", view === "farm");
    $("nav-alarms").classList.toggle("active", view === "alarms");
    $("nav-hub").hidden = view !== "hub";
    if (view === "hub") { $("nav-hub").textContent = "Hub " + hubKey; $("nav-hub").href = location.hash; $("nav-hub").classList.add("active"); refreshHub(); }
    if (view === "farm") renderFarm();
    if (view === "alarms") renderAlarms();
    document.body.dataset.view = view;
  }
  window.addEventListener("hashchange", route);
  function moveFocus(items, dir) {
    const cur = items.indexOf(document.activeElement);
    if (dir === "h") return;
    let i = cur < 0 ? 0 : cur;
    if (dir === "left") i--; else if (dir === "right") i++;
    else if (items[0] && items[0].classList.contains("tile")) {
      const cols = Math.max(1, Math.round($("tiles").clientWidth / items[0].offsetWidth));
      i += dir === "down" ? cols : -cols;
    } else i += dir === "down" ? 1 : -1;
    i = Math.max(0, Math.min(items.length - 1, i));
    if (items[i]) items[i].focus();
  }
  document.addEventListener("keydown", (e) => {
    const typing = /INPUT|SELECT|TEXTAREA/.test(document.activeElement.tagName);
    if (e.key === "Escape") { if (typing) document.activeElement.blur(); else location.hash = "#/farm"; return; }
    if (typing || e.ctrlKey || e.metaKey || e.altKey) return;
    const dirs = { ArrowLeft: "left", ArrowRight: "right", ArrowUp: "up", ArrowDown: "down" };
    if (e.key === "1") location.hash = "#/farm";
    else if (e.key === "2") location.hash = "#/alarms";
    else if (e.key === "/") { e.preventDefault(); location.hash = "#/farm"; $("filter").focus(); }
    else if (dirs[e.key]) {
      const items = view === "farm" ? [...$("tiles").children]
        : [...document.querySelectorAll(view === "alarms" ? "#alarms tbody tr" : "#hub-alarms tbody tr")];
      if (items.length) { e.preventDefault(); moveFocus(items, dirs[e.key]); }
    } else if (e.key === "Enter" && document.activeElement.dataset.alarm) {
      const b = document.activeElement.querySelector("button.ack"); if (b) ack(b);
    }
  });
  for (const id of ["filter", "state-filter", "sort"]) $(id).addEventListener("input", renderFarm);
  $("alarm-filter").addEventListener("input", renderAlarms);

  // ---------- live updates ----------
  function banner() {
    const b = $("banner");
    if (offline()) {
      b.hidden = false;
      b.textContent = `no connection to the server since ${fmtTime(lastMsg || Date.now())}: lights show NO DATA until it is back`;
      document.body.classList.add("offline");
    } else { b.hidden = true; document.body.classList.remove("offline"); }
  }
  function connect() {
    const es = new EventSource("/api/events");
    es.addEventListener("open", () => { hw.connected = true; banner(); });
    es.addEventListener("farm", (e) => {
      lastMsg = Date.now(); hw.connected = true; hw.updates++;
      hw.farm = JSON.parse(e.data);
      renderSummary(); banner();
      if (view === "farm") renderFarm();
      if (view === "hub") refreshHub();
    });
    es.addEventListener("alarms", (e) => {
      hw.alarms = JSON.parse(e.data);
      if (view === "alarms") renderAlarms();
    });
    es.addEventListener("error", () => { hw.connected = false; });
  }
  setInterval(() => {
    const was = document.body.classList.contains("offline");
    banner();
    if (was !== offline()) { renderSummary(); if (view === "farm") renderFarm(); if (view === "hub" && hw.hub) renderHub(hw.hub); }
  }, 1000);
  route();
  connect();
})();
