/* The web view of a flight recording: plain DOM + canvas, no library (mission/web/data.py has the
   data format). window.view is the page's state, read by the tests. */
"use strict";
(function () {
  const STATUS = ["none", "INVALID", "RUNNING", "SUCCESS", "FAILURE"];
  const KF = 64;          // a snapshot of the tree's state every KF ticks
  const ROBOT_R = 0.17;   // m, the robot's drawn radius
  const EPS = 1e-6;
  const $ = (id) => document.getElementById(id);
  const V = window.view = { ready: false, tick: 0, updates: 0, live: false, ended: false, loadMs: null };

  // ------------------------------------------------------------------ the data, appended chunk by chunk
  const D = {
    nodes: null, map: null, meta: {}, truthObjects: [], s: [], v: [], t: [], tree: [], pose: [], truth: [],
    cmd: [], plans: [], objects: [], events: [], transcript: [], recoveries: [], faults: [],
    scanInfo: null, scanTicks: [], scanChunks: [], bbAt: new Map(), bbKeys: new Map(),
  };
  let tipState = null;   // the tree's state after the last tick ingested
  const frames = [];     // frames[j]: a copy of the state after tick j * KF

  function append(dst, src) { for (let i = 0; i < src.length; i++) dst.push(src[i]); }

  async function inflate(b64) {
    const bin = atob(b64), n = bin.length, bytes = new Uint8Array(n);
    for (let i = 0; i < n; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Response(stream).arrayBuffer();
  }

  function newState(n) {
    return { status: new Uint8Array(n), msg: new Int32Array(n).fill(-1), ticked: new Uint8Array(n),
             last: new Int32Array(n).fill(-1) };
  }
  function copyState(s) {
    return { status: s.status.slice(), msg: s.msg.slice(), ticked: s.ticked.slice(), last: s.last.slice() };
  }
  function applyTick(s, k) {
    const d = D.tree[k];
    if (!d) return;
    const ch = d[0], came = d[1], gone = d[2];
    for (let i = 0; i < ch.length; i += 3) { s.status[ch[i]] = ch[i + 1]; s.msg[ch[i]] = ch[i + 2]; }
    for (const id of came) s.ticked[id] = 1;
    for (const id of gone) { s.ticked[id] = 0; s.last[id] = k - 1; }
  }
  function stateAt(k) {
    const j = Math.min(Math.floor(k / KF), frames.length - 1);
    const s = copyState(frames[j]);
    for (let i = j * KF + 1; i <= k; i++) applyTick(s, i);
    return s;
  }

  // the last entry of a tick-sorted list with entry[0] <= k (or null)
  function lastLE(arr, k, key) {
    let lo = 0, hi = arr.length - 1, best = -1;
    while (lo <= hi) {
      const mid = (lo + hi) >> 1, v = key ? key(arr[mid]) : arr[mid][0];
      if (v <= k) { best = mid; lo = mid + 1; } else hi = mid - 1;
    }
    return best;
  }
  function tickAt(t) { return Math.max(0, lastLE(D.t, t + EPS, (x) => x)); }

  async function ingest(c) {
    if (c.s) append(D.s, c.s);
    if (c.v) append(D.v, c.v);
    if (c.meta) D.meta = c.meta;
    if (c.truth_objects) D.truthObjects = c.truth_objects;
    if (c.scan_info) D.scanInfo = c.scan_info;
    if (c.nodes) { D.nodes = c.nodes; buildTree(); }
    if (c.map) await buildMap(c.map);
    if (c.t && c.t.length) {
      const k0 = D.t.length;
      append(D.t, c.t);
      append(D.tree, c.tree);
      if (!tipState) tipState = newState(D.nodes ? D.nodes.length : 0);
      for (let k = k0; k < D.t.length; k++) {
        applyTick(tipState, k);
        if (k % KF === 0) frames.push(copyState(tipState));
      }
    }
    if (c.bb) for (const [tick, writes] of c.bb) {
      const at = D.bbAt.get(tick);
      D.bbAt.set(tick, at ? at.concat(writes) : writes);
      for (const [key, writer, val] of writes) {
        if (val < 0) continue;
        let h = D.bbKeys.get(key);
        if (!h) D.bbKeys.set(key, h = []);
        h.push([tick, val, writer]);
      }
    }
    for (const f of ["pose", "truth", "cmd", "plans", "objects"]) if (c[f]) append(D[f], c[f]);
    if (c.scan) {
      const n = D.scanInfo.n, a = new Uint16Array(await inflate(c.scan.z));
      for (let j = 0; j < a.length; j += n) {  // each ray was stored as its difference from the one before
        let acc = 0;
        for (let i = j; i < j + n; i++) { acc = (acc + a[i]) & 0xffff; a[i] = acc; }
      }
      D.scanChunks.push({ j0: D.scanTicks.length, a });
      append(D.scanTicks, c.scan.ticks);
    }
    addLog(c);
    V.updates++;
    const last = D.t.length - 1;
    slider.max = String(Math.max(0, last));
    placeMarks();
    if (V.live && $("follow").checked) setTick(last); else if (D.t.length) render();
  }

  // ------------------------------------------------------------------ the tree
  let rows = [];
  function buildTree() {
    const root = $("tree");
    root.textContent = "";
    rows = [];
    const make = (id) => {
      const [name, type, , children] = D.nodes[id];
      const li = document.createElement("li");
      li.dataset.id = id;
      const row = document.createElement("div");
      row.className = "row st-none";
      row.dataset.id = id;
      row.dataset.status = "none";
      row.innerHTML = `<span class="tog">${children.length ? "\u25be" : ""}</span><span class="dot"></span>` +
        `<span class="name"></span><span class="type"></span><span class="msg"></span>`;
      row.querySelector(".name").textContent = name;
      row.querySelector(".type").textContent = type;
      li.appendChild(row);
      rows[id] = row;
      if (children.length) {
        const ul = document.createElement("ul");
        for (const c of children) ul.appendChild(make(c));
        li.appendChild(ul);
        row.querySelector(".tog").addEventListener("click", () => toggle(li));
      }
      return li;
    };
    const ul = document.createElement("ul");
    ul.appendChild(make(0));
    root.appendChild(ul);
  }
  function toggle(li, collapsed) {
    const c = li.classList.toggle("collapsed", collapsed);
    const tog = li.querySelector(":scope > .row > .tog");
    if (tog && tog.textContent) tog.textContent = c ? "\u25b8" : "\u25be";
  }
  let lastState = null;
  function renderTree(k) {
    const s = lastState = stateAt(k);
    for (let id = 0; id < rows.length; id++) {
      const row = rows[id], st = STATUS[s.status[id]] || "none";
      const ticked = s.ticked[id] === 1;
      row.className = `row st-${st}` + (ticked ? "" : " stale") + (ticked && st === "RUNNING" ? " path" : "");
      row.dataset.status = st;
      row.dataset.last = ticked ? k : s.last[id];
      const msg = s.msg[id] >= 0 ? D.s[s.msg[id]] : "";
      const m = row.lastChild;
      if (m.textContent !== msg) m.textContent = msg;
    }
  }
  function tipText(id) {
    const s = lastState, [name, type] = D.nodes[id];
    const st = STATUS[s.status[id]] || "none", msg = s.msg[id] >= 0 ? D.s[s.msg[id]] : "";
    const last = s.ticked[id] ? V.tick : s.last[id];
    let when = "never ticked yet";
    if (last >= 0) when = last === V.tick ? "ticked in this tick" : `last ticked at ${D.t[last].toFixed(1)} s (tick ${last})`;
    return `${name} (${type})\n${st}: ${msg || "(no feedback message)"}\n${when}`;
  }

  // ------------------------------------------------------------------ the map
  const canvas = $("map"), ctx = canvas.getContext("2d");
  let geo = null, mapImage = null;
  async function buildMap(m) {
    const cells = new Uint8Array(await inflate(m.cells));
    const img = document.createElement("canvas");
    img.width = m.w; img.height = m.h;
    const ictx = img.getContext("2d"), data = ictx.createImageData(m.w, m.h);
    for (let r = 0; r < m.h; r++) for (let c = 0; c < m.w; c++) {
      const v = cells[r * m.w + c], o = ((m.h - 1 - r) * m.w + c) * 4;  // row 0 is at the origin (the bottom)
      const g = v >= 100 ? 40 : v > 0 ? 205 : 255;
      data.data[o] = data.data[o + 1] = data.data[o + 2] = g; data.data[o + 3] = 255;
    }
    ictx.putImageData(data, 0, 0);
    D.map = m;
    mapImage = img;
    setGeometry(m.ox, m.oy, m.w * m.res, m.h * m.res);
  }
  function setGeometry(x0, y0, wm, hm) {
    const room = 560;
    const scale = Math.max(40, Math.floor(room / Math.max(wm, hm)));  // px per metre
    geo = { x0, y0, wm, hm, scale };
    canvas.width = Math.round(wm * scale); canvas.height = Math.round(hm * scale);
  }
  function fallbackGeometry() {  // no /map recorded: the extent of what was (poses, objects), 1 m around
    let xs = [], ys = [];
    for (const p of D.pose) { xs.push(p[1]); ys.push(p[2]); }
    for (let j = 0; D.scanInfo && j < D.scanTicks.length; j += 50) {  // (and how far the scans reached)
      const pj = lastLE(D.pose, D.scanTicks[j]), ch = D.scanChunks[lastLE(D.scanChunks, j, (c) => c.j0)];
      if (pj < 0) continue;
      const [, ex, ey, eyaw] = D.pose[pj], { n, a0, da } = D.scanInfo;
      for (let i = 0; i < n; i += 10) {
        const r = ch.a[(j - ch.j0) * n + i] / 100;
        if (r) { xs.push(ex + r * Math.cos(eyaw + a0 + i * da)); ys.push(ey + r * Math.sin(eyaw + a0 + i * da)); }
      }
    }
    for (const p of D.truth) { xs.push(p[1]); ys.push(p[2]); }
    for (const o of D.truthObjects) { xs.push(o[1]); ys.push(o[2]); }
    if (!xs.length) { xs = [0]; ys = [0]; }
    const x0 = Math.min(...xs) - 1, y0 = Math.min(...ys) - 1;
    setGeometry(x0, y0, Math.max(...xs) + 1 - x0, Math.max(...ys) + 1 - y0);
  }
  let scanMap = null, scanMapCount = -1;
  function scanMapImage() {  // no /map: the walls as the scans saw them (every 10th scan, placed by the estimate)
    const n = D.scanTicks.length;
    if (!D.scanInfo || !n) return null;
    if (scanMap && n - scanMapCount < 200) return scanMap;
    scanMap = document.createElement("canvas");
    scanMap.width = canvas.width; scanMap.height = canvas.height;
    const c2 = scanMap.getContext("2d"), { n: rays, a0, da, mount } = D.scanInfo;
    c2.fillStyle = "#fff"; c2.fillRect(0, 0, scanMap.width, scanMap.height); c2.fillStyle = "rgba(60,60,60,.35)";
    for (let j = 0; j < n; j += 10) {
      const pj = lastLE(D.pose, D.scanTicks[j]);
      if (pj < 0) continue;
      const [, ex, ey, eyaw] = D.pose[pj], ch = D.scanChunks[lastLE(D.scanChunks, j, (c) => c.j0)];
      const off = (j - ch.j0) * rays, c = Math.cos(eyaw), s = Math.sin(eyaw);
      const lx = ex + c * mount[0] - s * mount[1], ly = ey + s * mount[0] + c * mount[1];
      for (let i = 0; i < rays; i += 2) {
        const cm = ch.a[off + i];
        if (!cm) continue;
        const a = eyaw + a0 + i * da, [u, v] = px(lx + cm / 100 * Math.cos(a), ly + cm / 100 * Math.sin(a));
        c2.fillRect(u - 1, v - 1, 2, 2);
      }
    }
    scanMapCount = n;
    return scanMap;
  }
  function px(x, y) { return [(x - geo.x0) * geo.scale, (geo.y0 + geo.hm - y) * geo.scale]; }
  V.worldToPx = (x, y) => px(x, y);

  const COLOURS = { red: "#e5261f", green: "#1a9e3a", blue: "#2353d8", yellow: "#e8c20c", black: "#222", white: "#f4f4f4" };
  const KIND = { face: "#e0a878", ring: "#d33", cylinder: "#2b6fd6", coin: "#e0b000" };
  function objColour(kind, label) {
    const word = label.split(" ").pop();
    return kind !== "face" && COLOURS[word] ? COLOURS[word] : (KIND[kind] || "#888");
  }
  function drawPoseTrail(list, k, style, dash) {
    const j = lastLE(list, k);
    if (j < 0) return null;
    ctx.beginPath();
    for (let i = 0; i <= j; i++) {
      const [x, y] = px(list[i][1], list[i][2]);
      if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y);
    }
    ctx.strokeStyle = style; ctx.lineWidth = 1.5; ctx.setLineDash(dash || []); ctx.stroke(); ctx.setLineDash([]);
    return list[j];
  }
  function label(text, x, y, colour) {
    ctx.font = "11px system-ui, sans-serif";
    ctx.lineWidth = 3; ctx.strokeStyle = "rgba(255,255,255,.85)"; ctx.strokeText(text, x, y);
    ctx.fillStyle = colour || "#222"; ctx.fillText(text, x, y);
  }
  function renderMap(k) {
    if (!geo) fallbackGeometry();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#fafafa"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (mapImage) { ctx.imageSmoothingEnabled = false; ctx.drawImage(mapImage, 0, 0, canvas.width, canvas.height); }
    else { const img = scanMapImage(); if (img) ctx.drawImage(img, 0, 0); }
    const showTruth = $("show-truth").checked && (D.truth.length > 0 || D.truthObjects.length > 0);
    if (showTruth) for (const [kind, x, y, text] of D.truthObjects) {  // the simulator's objects: hollow squares
      const [u, v] = px(x, y);
      ctx.strokeStyle = "#e36209"; ctx.lineWidth = 1; ctx.setLineDash([2, 2]); ctx.strokeRect(u - 6, v - 6, 12, 12); ctx.setLineDash([]);
    }
    const truth = showTruth ? drawPoseTrail(D.truth, k, "rgba(227,98,9,.55)", [4, 3]) : null;
    const est = drawPoseTrail(D.pose, k, "rgba(31,111,235,.6)");
    // the current plan: the last path made by a node that is running in this tick
    let plan = null;
    const pj = lastLE(D.plans, k);
    for (let i = pj; i >= 0 && i > pj - 40; i--) {
      const p = D.plans[i], node = p[1];
      if (lastState && node != null && lastState.ticked[node] && lastState.status[node] === 2) { plan = p; break; }
    }
    if (plan) {
      const xy = plan[4];
      ctx.beginPath();
      for (let i = 0; i < xy.length; i += 2) { const [u, v] = px(xy[i], xy[i + 1]); if (i) ctx.lineTo(u, v); else ctx.moveTo(u, v); }
      ctx.strokeStyle = "#8250df"; ctx.lineWidth = 2.5; ctx.stroke();
      if (plan[3].length >= 2) {
        const [u, v] = px(plan[3][0], plan[3][1]);
        ctx.fillStyle = "#8250df"; ctx.beginPath(); ctx.arc(u, v, 4, 0, 2 * Math.PI); ctx.fill();
      }
    }
    // the laser scan, placed where the robot believes it is
    let scanPts = 0;
    const sj = lastLE(D.scanTicks, k, (x) => x);
    if ($("show-scan").checked && est && sj >= 0 && D.scanInfo) {
      const ch = D.scanChunks[lastLE(D.scanChunks, sj, (c) => c.j0)];
      const { n, a0, da, mount } = D.scanInfo, off = (sj - ch.j0) * n;
      const [, ex, ey, eyaw] = est, c = Math.cos(eyaw), s = Math.sin(eyaw);
      const lx = ex + c * mount[0] - s * mount[1], ly = ey + s * mount[0] + c * mount[1];
      ctx.fillStyle = "#e5261f";
      for (let i = 0; i < n; i++) {
        const cm = ch.a[off + i];
        if (!cm) continue;
        const r = cm / 100, a = eyaw + a0 + i * da;
        const [u, v] = px(lx + r * Math.cos(a), ly + r * Math.sin(a));
        ctx.fillRect(u - 1, v - 1, 2, 2);
        scanPts++;
      }
    }
    // the tracked objects: confirmed filled, unconfirmed hollow with a question mark
    const oj = lastLE(D.objects, k), objs = oj >= 0 ? D.objects[oj][1] : [];
    for (const [kind, x, y, text, confirmed] of objs) {
      const [u, v] = px(x, y), col = objColour(kind, text);
      ctx.beginPath(); ctx.arc(u, v, 6, 0, 2 * Math.PI);
      if (confirmed) { ctx.fillStyle = col; ctx.fill(); ctx.strokeStyle = "#222"; ctx.lineWidth = 1; ctx.stroke(); }
      else { ctx.strokeStyle = col === "#f4f4f4" ? "#999" : col; ctx.lineWidth = 2; ctx.setLineDash([2, 2]); ctx.stroke(); ctx.setLineDash([]); }
      label(confirmed ? text : text + " ?", u + 8, v - 6, confirmed ? "#222" : "#777");
    }
    // the true pose (the simulator's, not known to the robot), apart: a dashed orange outline
    if (truth) {
      const [u, v] = px(truth[1], truth[2]), r = ROBOT_R * geo.scale;
      ctx.strokeStyle = "#e36209"; ctx.lineWidth = 1.5; ctx.setLineDash([3, 2]);
      ctx.beginPath(); ctx.arc(u, v, r, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
      label("truth", u + r + 2, v + r + 8, "#e36209");
    }
    // the estimate: a filled disc with its heading
    V.robot = null;
    if (est) {
      const [, x, y, yaw] = est, [u, v] = px(x, y), r = ROBOT_R * geo.scale;
      ctx.fillStyle = "#1f6feb"; ctx.strokeStyle = "#0a3069"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(u, v, r, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(u + 0.35 * r * Math.cos(yaw), v - 0.35 * r * Math.sin(yaw));
      ctx.lineTo(u + 1.5 * r * Math.cos(yaw), v - 1.5 * r * Math.sin(yaw)); ctx.strokeStyle = "#fff"; ctx.lineWidth = 2; ctx.stroke();
      V.robot = { x, y, yaw, px: u, py: v };
    }
    const cj = lastLE(D.cmd, k), cmd = cj >= 0 ? D.cmd[cj] : null;
    const f = (n, d) => (n >= 0 ? "\u2007" : "") + n.toFixed(d);
    $("readout").innerHTML = est ?
      `<b>estimate</b> <span id="est">x ${f(est[1], 3)} m, y ${f(est[2], 3)} m, yaw ${f(est[3], 3)} rad</span>` +
      (truth ? ` &nbsp; <b style="color:#e36209">truth</b> x ${f(truth[1], 3)}, y ${f(truth[2], 3)}` : "") +
      (cmd ? ` &nbsp; <b>cmd</b> v ${cmd[1].toFixed(2)} m/s, \u03c9 ${cmd[2].toFixed(2)} rad/s` : "") +
      ` &nbsp; ${scanPts} scan points` : "no pose estimate yet";
    if (est) { const e = $("est"); e.dataset.x = est[1]; e.dataset.y = est[2]; e.dataset.yaw = est[3]; }
  }

  // ------------------------------------------------------------------ the blackboard
  const openValues = new Set();
  function renderBlackboard(k) {
    const tb = $("bb").tBodies[0], now = D.bbAt.get(k) || [];
    const written = new Map(now.map((w) => [w[0], w[2] >= 0 ? "changed" : "same"]));
    const rowsOut = [];
    for (const [key, hist] of D.bbKeys) {
      const j = lastLE(hist, k);
      if (j < 0) continue;
      rowsOut.push([D.s[key], D.v[hist[j][1]], D.s[hist[j][2]], written.get(key) || ""]);
    }
    for (const [key] of now) if (!D.bbKeys.has(key) || lastLE(D.bbKeys.get(key), k) < 0)
      rowsOut.push([D.s[key], "(a value written before the recording started)", "", "same"]);
    rowsOut.sort((a, b) => (a[0] < b[0] ? -1 : 1));
    const frag = document.createDocumentFragment();
    for (const [key, value, writer, how] of rowsOut) {
      const tr = document.createElement("tr");
      tr.className = how;
      tr.dataset.key = key;
      tr.title = how === "changed" ? "written in this tick, a new value" : how === "same" ? "written in this tick, the same value" : "";
      tr.innerHTML = `<td class="k"></td><td class="v"></td><td class="w"></td>`;
      tr.children[0].textContent = key;
      tr.children[1].textContent = value;
      tr.children[2].textContent = writer;
      if (openValues.has(key)) tr.children[1].classList.add("open");
      frag.appendChild(tr);
    }
    tb.textContent = "";
    tb.appendChild(frag);
  }
  $("bb").addEventListener("click", (e) => {
    const td = e.target.closest("td.v");
    if (!td) return;
    const key = td.parentElement.dataset.key;
    if (td.classList.toggle("open")) openValues.add(key); else openValues.delete(key);
  });
  $("bb-changed").addEventListener("change", (e) => $("bb").classList.toggle("only", e.target.checked));

  // ------------------------------------------------------------------ events and transcript
  const logItems = { events: [], transcript: [] };
  function addLog(c) {
    const items = [];
    for (const [t, text] of c.events || []) items.push(["events", t, "ev", "", text]);
    for (const [t, kind, trigger] of c.recoveries || []) items.push(["events", t, "rec", "recovery", `${kind}: ${trigger}`]);
    for (const [t, text] of c.faults || []) items.push(["events", t, "fault", "fault", text]);
    for (const [t, who, text] of c.transcript || []) items.push(["transcript", t, who === "heard" ? "say heard" : "say", who, text]);
    items.sort((a, b) => a[1] - b[1]);
    for (const [list, t, cls, who, text] of items) {
      const li = document.createElement("li");
      li.className = cls;
      li.dataset.t = t;
      li.innerHTML = `<span class="t">${t.toFixed(1)} s</span>` + (who ? `<span class="who"></span>` : "") + `<span class="x"></span>`;
      if (who) li.querySelector(".who").textContent = who;
      li.querySelector(".x").textContent = text;
      li.title = "move the slider here";
      li.addEventListener("click", () => { pause(); setTick(tickAt(t)); });
      const ol = $(list), arr = logItems[list];
      let at = arr.length;  // (kept in time order; a live chunk's items come after the ones before)
      while (at > 0 && arr[at - 1].t > t) at--;
      ol.insertBefore(li, at < arr.length ? arr[at].li : null);
      arr.splice(at, 0, { t, li, cls });
    }
  }
  function renderLog(name, t) {
    const arr = logItems[name], pane = $(name).parentElement;
    let current = null;
    for (const it of arr) {
      const past = it.t <= t + EPS;
      it.li.classList.toggle("future", !past);
      it.li.classList.remove("current");
      if (past && (name !== "events" || it.cls === "ev")) current = it;
    }
    if (current) {
      current.li.classList.add("current");
      const top = current.li.getBoundingClientRect().top - pane.getBoundingClientRect().top + pane.scrollTop;
      const h = pane.clientHeight;
      if (top < pane.scrollTop + 24 || top > pane.scrollTop + h - 20) pane.scrollTop = Math.max(0, top - h / 2);
    }
  }
  function placeMarks() {
    const marks = $("marks"), n = D.t.length;
    marks.textContent = "";
    if (n < 2) return;
    const t0 = D.t[0], span = D.t[n - 1] - t0 || 1;
    const add = (t, cls, text) => {
      const i = document.createElement("i");
      i.className = cls; i.style.left = `calc(${(100 * (t - t0) / span).toFixed(3)}% - 1px)`; i.title = `${t.toFixed(1)} s  ${text}`;
      i.addEventListener("click", () => { pause(); setTick(tickAt(t)); });
      marks.appendChild(i);
    };
    for (const it of logItems.events) add(it.t, it.cls === "ev" ? "ev" : "rec", it.li.textContent);
    for (const it of logItems.transcript) add(it.t, "say", it.li.textContent);
  }

  // ------------------------------------------------------------------ the time line
  const slider = $("slider");
  function render() {
    const k = V.tick, t = D.t[k] || 0;
    renderTree(k);
    renderMap(k);
    renderBlackboard(k);
    renderLog("events", t);
    renderLog("transcript", t);
    const end = D.t.length ? D.t[D.t.length - 1] : 0;
    $("clock").textContent = `t = ${t.toFixed(1)} s of ${end.toFixed(1)}  (tick ${k} / ${Math.max(0, D.t.length - 1)})`;
  }
  function setTick(k) {
    if (!D.t.length) return;
    k = Math.max(0, Math.min(D.t.length - 1, Math.round(k)));
    V.tick = k;
    slider.value = String(k);
    if (V.live) $("follow").checked = k === D.t.length - 1 && $("follow").checked;
    render();
  }
  V.setTick = setTick;
  V.tickAt = tickAt;
  V.times = () => D.t;
  slider.addEventListener("input", () => {
    pause();
    if (V.live) $("follow").checked = Number(slider.value) === D.t.length - 1;
    setTick(Number(slider.value));
  });

  let playing = false, playFrom = 0, playT0 = 0;
  function play() {
    if (!D.t.length) return;
    if (V.tick >= D.t.length - 1 && !V.live) setTick(0);
    playing = true; $("play").innerHTML = "&#10074;&#10074;";
    playFrom = performance.now(); playT0 = D.t[V.tick];
    requestAnimationFrame(step);
  }
  function pause() { playing = false; $("play").innerHTML = "&#9654;"; }
  function step(now) {
    if (!playing) return;
    const t = playT0 + (now - playFrom) / 1000 * Number($("speed").value);
    const k = tickAt(t);
    if (k !== V.tick) setTick(k);
    if (k >= D.t.length - 1 && !V.live) { pause(); return; }
    requestAnimationFrame(step);
  }
  V.playing = () => playing;
  $("play").addEventListener("click", (e) => { e.currentTarget.blur(); if (playing) pause(); else play(); });
  $("speed").addEventListener("change", () => { if (playing) { playFrom = performance.now(); playT0 = D.t[V.tick]; } });
  document.addEventListener("keydown", (e) => {
    if (e.target && (e.target.tagName === "SELECT" || (e.target.tagName === "INPUT" && e.target.type !== "range" && e.target.type !== "checkbox"))) return;
    if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      e.preventDefault(); pause();
      setTick(V.tick + (e.key === "ArrowRight" ? 1 : -1) * (e.shiftKey ? 10 : 1));
    } else if (e.key === " " || e.code === "Space") {
      e.preventDefault();
      if (playing) pause(); else play();
    } else if (e.key === "Home") { e.preventDefault(); setTick(0); }
    else if (e.key === "End") { e.preventDefault(); if (V.live) $("follow").checked = true; setTick(D.t.length - 1); }
  });
  document.addEventListener("keyup", (e) => {  // (space on a focused button or box would click it again on keyup)
    if ((e.key === " " || e.code === "Space") && e.target && e.target.tagName !== "SELECT") e.preventDefault();
  });
  $("show-truth").addEventListener("change", render);
  $("show-scan").addEventListener("change", render);
  $("expand").addEventListener("click", () => document.querySelectorAll("#tree li").forEach((li) => toggle(li, false)));
  $("collapse").addEventListener("click", () => {  // keep open only what was ticked in this tick
    document.querySelectorAll("#tree li").forEach((li) => {
      if (li.querySelector(":scope > ul")) toggle(li, !(lastState && lastState.ticked[Number(li.dataset.id)] && lastState.status[Number(li.dataset.id)] === 2));
    });
  });
  const tip = $("tip");
  $("tree").addEventListener("mouseover", (e) => {
    const row = e.target.closest(".row");
    if (!row || !lastState) { tip.hidden = true; return; }
    tip.textContent = tipText(Number(row.dataset.id));
    tip.hidden = false;
  });
  $("tree").addEventListener("mousemove", (e) => {
    tip.style.left = Math.min(window.innerWidth - 490, e.clientX + 14) + "px"; tip.style.top = (e.clientY + 14) + "px";
  });
  $("tree").addEventListener("mouseleave", () => { tip.hidden = true; });

  // ------------------------------------------------------------------ start
  async function start() {
    const el = $("view-data"), text = el.textContent.trim();
    const legend = [["#1f6feb", "estimate and trail"], ["#8250df", "current plan"], ["#e5261f", "laser scan"]];
    $("map-legend").innerHTML = legend.map(([c, t]) => `<span style="background:${c}"></span>${t}`).join("") +
      ` &nbsp; objects: filled confirmed, dashed unconfirmed (?)`;
    if (text && text !== "null") {
      const data = JSON.parse(text);
      document.title = data.title || document.title;
      for (const c of data.chunks) await ingest(c);
      if (D.truth.length || D.truthObjects.length) $("map-legend").innerHTML += ` &nbsp; <span style="background:#e36209"></span>truth (the simulator's pose and objects, never known to the robot)`;
      else $("show-truth").parentElement.hidden = true;
      setTick(0);
    }
    if (window.VIEW_LIVE) startLive();
    V.ready = true;
    V.loadMs = Math.round(performance.now());
    $("foot").textContent = `${D.t.length} ticks, ${D.nodes ? D.nodes.length : 0} nodes; shown in ${V.loadMs} ms after the page started loading.` +
      ` Keys: \u2190 \u2192 a tick (with shift: ten), space plays, Home / End. Click an event or a mark under the slider to go there.`;
  }
  function startLive() {
    V.live = true;
    $("follow-box").hidden = false;
    $("map-legend").innerHTML += ` &nbsp; <span style="background:#e36209"></span>truth (the simulator's pose, never known to the robot)`;
    let chain = Promise.resolve();
    const es = new EventSource("stream");
    $("live-state").textContent = "live: connecting";
    es.onmessage = (e) => {
      chain = chain.then(() => ingest(JSON.parse(e.data))).then(() => {
        $("live-state").textContent = `live: ${V.updates} updates`;
      });
    };
    es.addEventListener("end", () => {
      chain = chain.then(() => { V.ended = true; $("live-state").textContent = `the mission ended (${V.updates} updates)`; });
      es.close();
    });
    es.onerror = () => { if (!V.ended) $("live-state").textContent = "live: connection lost (the mission ended?)"; };
  }
  start().catch((err) => { $("foot").textContent = "could not show the recording: " + err; V.error = String(err); });
})();
