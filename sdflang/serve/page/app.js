// sdflang serve: the preview page (docs/serve.md). Plain JS, no build step, no network but
// this page's own server. Each change (a param, the camera, a new version of the scene) asks
// for a progressive frame: the server sends a quick preview, then the full frame unless a
// newer request came meanwhile; it keeps only the newest request waiting, so a drag always
// shows the newest position, and its end the full frame.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const view = $("view");
  const stats = { lastLatencyMs: null, frames: 0, lastPreviewMs: null, lastRenderMs: null,
                  engine: null, previews: 0, fulls: 0 };
  window.sdflangStats = stats;

  let ws = null;
  let scene = null;          // the last `scene` message
  let params = {};           // name -> array of numbers (the current values)
  let camera = null;         // {eye, target, up, fov}: what the frames show
  let ownCamera = false;     // the mouse moved the camera: it is sent (else the scene's own)
  let nextId = 1;
  let version = 0;           // bumped by every change
  let shownVersion = -1;     // the version of the frame on display
  const asked = new Map();   // request id -> {version, quality, t0}
  const inputTime = new Map(); // version -> performance.now() of its input event
  let pendingMeta = null;    // the `frame` message whose PNG comes next
  let frameCounter = 0;
  let shownUrl = null;
  let saveName = "frame.png";
  let rafQueued = false;

  // ------------------------------------------------------------------ connection
  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(`${proto}//${location.host}/ws`);
    ws.binaryType = "blob";
    ws.onopen = () => setStatus("connected", "ok");
    ws.onclose = () => {
      setStatus("disconnected: reconnecting…", "bad");
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data !== "string") { onPng(ev.data); return; }
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { return; }
      if (msg.type === "scene") onScene(msg);
      else if (msg.type === "frame") pendingMeta = msg;
      else if (msg.type === "error") onError(msg);
    };
  }

  function send(obj) {
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj));
  }

  function setStatus(text, cls) {
    const s = $("status");
    s.textContent = text;
    s.className = "status " + (cls || "");
  }

  // ------------------------------------------------------------------ requests
  function request(quality) {
    if (!scene || scene.dim === null) return;
    const id = nextId++;
    asked.set(id, { version, quality, t0: performance.now() });
    if (asked.size > 200) asked.delete(asked.keys().next().value);
    send({ type: "render", id, params: currentParams(), camera: ownCamera ? camera : null,
           quality });
  }

  function currentParams() {
    const out = {};
    for (const [name, v] of Object.entries(params)) out[name] = v.length === 1 ? v[0] : v.slice();
    return out;
  }

  // a change: a new version, its preview asked for at the next animation frame (one request
  // per frame of the screen however many input events come)
  function changed(byInput = true) {
    version += 1;
    if (byInput) inputTime.set(version, performance.now()); // what lastLatencyMs measures
    if (inputTime.size > 200) inputTime.delete(inputTime.keys().next().value);
    if (!rafQueued) {
      rafQueued = true;
      requestAnimationFrame(() => { rafQueued = false; request("progressive"); });
    }
  }

  // ------------------------------------------------------------------ frames
  function onPng(blob) {
    const meta = pendingMeta;
    pendingMeta = null;
    if (!meta) return;
    const req = asked.get(meta.id);
    if (meta.quality !== "preview") asked.delete(meta.id); // (a progressive id: its full next)
    if (meta.quality === "save") { download(blob); return; }
    const v = req ? req.version : -1;
    if (v < shownVersion) return; // an older state than the one on display
    if (!ownCamera && meta.camera) camera = meta.camera;
    if (meta.quality === "preview") stats.lastPreviewMs = meta.ms;
    const url = URL.createObjectURL(blob);
    const img = new Image();
    img.onload = () => {
      if (v < shownVersion || (v === shownVersion && meta.quality === "preview" && view.dataset.quality === "full")) {
        URL.revokeObjectURL(url);
        return;
      }
      shownVersion = v;
      view.src = url;
      if (shownUrl) URL.revokeObjectURL(shownUrl);
      shownUrl = url;
      frameCounter += 1;
      stats.frames = frameCounter;
      stats.engine = meta.engine;
      stats.lastRenderMs = meta.ms;
      if (meta.quality === "full") {
        stats.fulls += 1;
        const t0 = inputTime.get(v);
        if (t0 !== undefined) stats.lastLatencyMs = performance.now() - t0;
      } else {
        stats.previews += 1;
      }
      view.dataset.frame = String(frameCounter);
      view.dataset.quality = meta.quality;
      if (meta.quality === "full" && document.body.dataset.state !== "ready") document.body.dataset.state = "ready";
      $("engine").textContent = meta.engine ? meta.engine + " engine" : "";
      $("timing").textContent = `${meta.width}×${meta.height} ${meta.ms.toFixed(0)} ms` +
        (meta.quality === "full" && stats.lastLatencyMs !== null ? ` · input→frame ${stats.lastLatencyMs.toFixed(0)} ms` : "");
    };
    img.onerror = () => URL.revokeObjectURL(url);
    img.src = url;
  }

  function download(blob) {
    const url = URL.createObjectURL(blob);
    const a = document.createElement("a");
    a.href = url;
    a.download = saveName;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
    message(`saved ${saveName}`);
  }

  function onError(msg) {
    message(msg.text);
  }

  function message(text) {
    const box = $("messages");
    const div = document.createElement("div");
    div.className = "message";
    div.textContent = text;
    box.prepend(div);
    while (box.children.length > 5) box.lastChild.remove();
    setTimeout(() => div.remove(), 8000);
  }

  // ------------------------------------------------------------------ the scene
  function onScene(msg) {
    const first = scene === null;
    const wasParams = scene ? JSON.stringify(scene.params.map((p) => [p.name, p.dim, p.lo, p.hi])) : null;
    scene = msg;
    $("file-name").textContent = msg.file;
    document.title = `${msg.file} · sdflang serve`;
    saveName = msg.file.replace(/\.sdf$/i, "") + ".png";
    showSource(msg);
    showDiagnostics(msg);
    if (msg.gone) setStatus("the file is gone: showing the last image", "bad");
    else if (!msg.ok) setStatus(msg.dim === null ? "the scene has errors" : "errors: showing the last good image", "bad");
    else setStatus("ok", "ok");
    if (msg.dim === null) return; // no good version yet: nothing to render
    const nowParams = JSON.stringify(msg.params.map((p) => [p.name, p.dim, p.lo, p.hi]));
    const old = params;
    params = {};
    for (const p of msg.params) {
      const kept = old[p.name];
      let v = (kept && kept.length === p.dim && !first) ? kept.slice() : p.value.slice();
      if (p.lo !== null) v = v.map((x, i) => Math.min(Math.max(x, p.lo[i]), p.hi[i]));
      params[p.name] = v;
    }
    if (first || nowParams !== wasParams) buildParams(msg.params);
    else syncInputs();
    if (!ownCamera) camera = msg.camera;
    view.classList.toggle("flat", !!msg.flat);
    const overlay = $("overlay");
    overlay.hidden = !msg.flat;
    overlay.textContent = msg.flat ? "a 2D scene shown flat: no orbit, pan or zoom" : "";
    $("hint").textContent = msg.flat ? "a flat 2D view has no camera to move"
      : "left-drag: orbit · right- or shift-drag: pan · wheel: zoom";
    $("reset-camera").disabled = !!msg.flat;
    if (msg.ok || first) changed(false);
  }

  function showSource(msg) {
    const pre = $("source");
    const bad = new Set(msg.diagnostics.filter((d) => d.line !== null).map((d) => d.line));
    pre.textContent = "";
    const lines = msg.source.split("\n");
    if (lines.length > 1 && lines[lines.length - 1] === "") lines.pop();
    const frag = document.createDocumentFragment();
    lines.forEach((text, i) => {
      const span = document.createElement("span");
      span.className = "line" + (bad.has(i + 1) ? " error" : "");
      span.dataset.line = String(i + 1);
      span.textContent = text;
      frag.appendChild(span);
    });
    pre.appendChild(frag);
    const firstBad = pre.querySelector(".line.error");
    if (firstBad) firstBad.scrollIntoView({ block: "center" });
  }

  function showDiagnostics(msg) {
    const box = $("diagnostics");
    box.textContent = "";
    for (const d of msg.diagnostics) {
      const div = document.createElement("div");
      div.className = "diagnostic";
      if (d.line !== null) div.dataset.line = String(d.line);
      if (d.file) div.dataset.file = d.file;
      div.textContent = d.text;
      div.addEventListener("click", () => {
        const line = document.querySelector(`#source .line[data-line="${d.line}"]`);
        if (line) {
          line.scrollIntoView({ block: "center" });
          line.classList.add("flash");
          setTimeout(() => line.classList.remove("flash"), 800);
        }
      });
      box.appendChild(div);
    }
    $("diag-count").textContent = msg.diagnostics.length ? `(${msg.diagnostics.length})` : "";
  }

  // ------------------------------------------------------------------ params
  const AXES = ["x", "y", "z", "w"];

  function fmt(x) {
    if (!isFinite(x)) return String(x);
    const r = Number(x.toPrecision(6));
    return String(Math.abs(r) < 1e-12 ? 0 : r);
  }

  function buildParams(list) {
    const box = $("params");
    box.textContent = "";
    if (!list.length) {
      box.innerHTML = '<p class="empty">no params</p>';
      return;
    }
    for (const p of list) {
      const div = document.createElement("div");
      div.className = "param";
      const head = document.createElement("div");
      head.className = "name";
      const nm = document.createElement("span");
      nm.textContent = p.name;
      const rg = document.createElement("span");
      rg.className = "range";
      rg.textContent = p.lo === null ? "unbounded" : rangeText(p);
      head.append(nm, rg);
      div.appendChild(head);
      for (let i = 0; i < p.dim; i++) {
        const row = document.createElement("div");
        row.className = "row";
        if (p.dim > 1) {
          const ax = document.createElement("span");
          ax.className = "axis";
          ax.textContent = AXES[i] || String(i);
          row.appendChild(ax);
        }
        const input = document.createElement("input");
        input.dataset.param = p.name;
        if (p.dim > 1) input.dataset.component = String(i);
        let out = null;
        if (p.lo !== null) {
          input.type = "range";
          input.min = String(p.lo[i]);
          input.max = String(p.hi[i]);
          const span = p.hi[i] - p.lo[i];
          // a round step near a thousandth of the range: values stay as a scene writes them
          input.step = span > 0 ? String(10 ** Math.floor(Math.log10(span / 1000))) : "any";
          out = document.createElement("output");
        } else {
          input.type = "number";
          input.step = "any";
        }
        input.value = String(params[p.name][i]);
        if (out) out.textContent = fmt(params[p.name][i]);
        input.addEventListener("input", () => {
          const x = parseFloat(input.value);
          if (!isFinite(x)) return;
          params[p.name][i] = x;
          if (out) out.textContent = fmt(x);
          changed();
        });
        row.appendChild(input);
        if (out) row.appendChild(out);
        div.appendChild(row);
      }
      box.appendChild(div);
    }
  }

  function rangeText(p) {
    const same = (a) => a.every((x) => x === a[0]);
    const show = (a) => (same(a) ? fmt(a[0]) : "(" + a.map(fmt).join(", ") + ")");
    return `${show(p.lo)} .. ${show(p.hi)}`;
  }

  function syncInputs() {
    for (const input of document.querySelectorAll("#params input[data-param]")) {
      const v = params[input.dataset.param];
      if (!v) continue;
      const i = input.dataset.component ? Number(input.dataset.component) : 0;
      if (document.activeElement !== input) input.value = String(v[i]);
      const out = input.parentElement.querySelector("output");
      if (out) out.textContent = fmt(v[i]);
    }
  }

  // ------------------------------------------------------------------ the camera
  const sub = (a, b) => a.map((x, i) => x - b[i]);
  const add = (a, b) => a.map((x, i) => x + b[i]);
  const mul = (a, k) => a.map((x) => x * k);
  const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
  const len = (a) => Math.sqrt(dot(a, a));
  const norm = (a) => mul(a, 1 / (len(a) || 1));
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

  function rotate(v, axis, angle) { // Rodrigues
    const k = norm(axis), c = Math.cos(angle), s = Math.sin(angle);
    return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
  }

  function cameraMovable() { return scene && !scene.flat && camera; }

  function orbit(dx, dy) {
    const up = norm(camera.up);
    let off = sub(camera.eye, camera.target);
    off = rotate(off, up, -dx * 0.008);
    const right = norm(cross(sub([0, 0, 0], off), up));
    const turned = rotate(off, right, -dy * 0.008);
    const cosUp = dot(norm(turned), up);
    if (Math.abs(cosUp) < 0.995) off = turned; // never over the pole: up stays valid
    camera = { ...camera, eye: add(camera.target, off) };
  }

  function pan(dx, dy) {
    const forward = norm(sub(camera.target, camera.eye));
    const right = norm(cross(forward, camera.up));
    const up2 = cross(right, forward);
    const dist = len(sub(camera.target, camera.eye));
    const h = view.clientHeight || 360;
    const k = (2 * dist * Math.tan((camera.fov * Math.PI) / 360)) / h;
    const move = add(mul(right, -dx * k), mul(up2, dy * k));
    camera = { ...camera, eye: add(camera.eye, move), target: add(camera.target, move) };
  }

  function zoom(deltaY) {
    const off = sub(camera.eye, camera.target);
    const d = len(off);
    const nd = Math.min(Math.max(d * Math.exp(deltaY * 0.0015), 1e-3), 1e6);
    camera = { ...camera, eye: add(camera.target, mul(off, nd / d)) };
  }

  let drag = null;
  view.addEventListener("contextmenu", (e) => e.preventDefault());
  view.addEventListener("pointerdown", (e) => {
    if (!cameraMovable()) return;
    e.preventDefault();
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.button === 1 || e.shiftKey };
    view.setPointerCapture(e.pointerId);
    view.classList.add("dragging");
  });
  view.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (!dx && !dy) return;
    if (drag.pan) pan(dx, dy); else orbit(dx, dy);
    ownCamera = true;
    changed();
  });
  const endDrag = () => { drag = null; view.classList.remove("dragging"); };
  view.addEventListener("pointerup", endDrag);
  view.addEventListener("pointercancel", endDrag);
  view.addEventListener("wheel", (e) => {
    if (!cameraMovable()) return;
    e.preventDefault();
    zoom(e.deltaMode === 1 ? e.deltaY * 30 : e.deltaY);
    ownCamera = true;
    changed();
  }, { passive: false });

  // ------------------------------------------------------------------ buttons
  function vec(a) { return "(" + a.map(fmt).join(", ") + ")"; }

  function sceneText() {
    const lines = [];
    if (scene && scene.flat) lines.push("// a 2D scene shown flat: no camera");
    else if (camera) {
      lines.push(`camera(eye = ${vec(camera.eye)}, target = ${vec(camera.target)}, ` +
                 `up = ${vec(camera.up)}, fov = ${fmt(camera.fov)});`);
    }
    for (const p of (scene ? scene.params : [])) {
      const v = params[p.name] || p.value;
      const value = p.dim === 1 ? fmt(v[0]) : vec(v);
      const range = p.lo === null ? "" : ` in ${p.dim === 1 ? fmt(p.lo[0]) : vec(p.lo)} .. ${p.dim === 1 ? fmt(p.hi[0]) : vec(p.hi)}`;
      lines.push(`param ${p.name} = ${value}${range};`);
    }
    return lines.join("\n");
  }

  $("copy-scene").addEventListener("click", () => {
    const text = sceneText();
    const area = $("scene-text");
    area.value = text;
    const fallback = () => {
      area.select();
      try { document.execCommand("copy"); } catch (e) { /* the text is in the box */ }
    };
    if (navigator.clipboard && window.isSecureContext) {
      navigator.clipboard.writeText(text).then(() => message("copied the camera and params"), fallback);
    } else {
      fallback();
    }
  });

  $("save-png").addEventListener("click", () => {
    if (!scene || scene.dim === null) return;
    const id = nextId++;
    asked.set(id, { version, quality: "save", t0: performance.now() });
    send({ type: "save", id, params: currentParams(), camera: ownCamera ? camera : null });
    message("rendering the frame to save…");
  });

  $("reset-camera").addEventListener("click", () => {
    ownCamera = false;
    if (scene) camera = scene.camera;
    changed();
  });

  $("reset-params").addEventListener("click", () => {
    if (!scene) return;
    for (const p of scene.params) params[p.name] = p.default.slice();
    syncInputs();
    changed();
  });

  connect();
})();
