// vkparallax serve: the page. It draws the frames the server sends and sends back what the
// user does -- view's key names (the server's Controls give them their meaning), pointer
// drags and scrolls in frame pixels, and scene fields from the sliders and pickers. All state
// lives on the server; the page only shows the state that comes with each frame.
// No build step, no libraries, nothing fetched from anywhere but this server.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const canvas = $("frame");
  const ctx2d = canvas.getContext("2d");
  const params = new URLSearchParams(location.search);
  const token = params.get("token");
  const startPass = params.get("pass"); // ?pass=NAME: the render pass shown at first

  const vkp = {
    // Public for tests and tools/serve_latency.py: the last hello/state/frame header, counts.
    hello: null,
    state: null,
    last: null,
    frames: 0,
    errors: [],
    latencies: [], // {seq, frame_ms, settled_ms}: input sent -> first frame / settled frame
    lastDownload: null,
    send: null,
    closed: null,
  };
  window.vkp = vkp;

  let ws = null;
  let seq = 0;
  let keyNames = new Set();
  let drawn = 0; // highest frame number drawn (decoding may finish out of order)
  const sentAt = new Map(); // seq -> performance.now() when sent
  const firstFrame = new Map(); // seq -> ms to the first frame showing it
  const drawTimes = [];

  // -- connection -----------------------------------------------------------------------------
  function connect() {
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    const query = new URLSearchParams();
    if (token) query.set("token", token);
    if (startPass) query.set("pass", startPass);
    const q = query.toString() ? "?" + query.toString() : "";
    ws = new WebSocket(`${scheme}//${location.host}/ws${q}`);
    ws.binaryType = "arraybuffer";
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") onText(JSON.parse(ev.data));
      else onBinary(ev.data);
    };
    ws.onclose = (ev) => {
      vkp.closed = { code: ev.code, reason: ev.reason };
      if (!overlay.dataset.fatal) {
        showOverlay(`connection closed (${ev.code}${ev.reason ? ": " + ev.reason : ""}): ` +
          "reload the page to reconnect");
      }
    };
  }

  function send(msg) {
    if (!ws || ws.readyState !== WebSocket.OPEN) return null;
    msg.seq = ++seq;
    sentAt.set(msg.seq, performance.now());
    if (sentAt.size > 512) sentAt.delete(sentAt.keys().next().value);
    ws.send(JSON.stringify(msg));
    return msg.seq;
  }
  vkp.send = send;

  // -- messages from the server ---------------------------------------------------------------
  function onText(msg) {
    if (msg.type === "hello") {
      vkp.hello = msg;
      keyNames = new Set(msg.key_names);
      buildControls(msg);
      showState(msg.state);
    } else if (msg.type === "error") {
      vkp.errors.push(msg);
      if (vkp.errors.length > 50) vkp.errors.shift();
      if (msg.fatal) {
        overlay.dataset.fatal = "1";
        showOverlay(msg.message);
      } else {
        say(msg.message, true);
      }
    } else if (msg.type === "help") {
      $("help").hidden = !$("help").hidden;
    }
  }

  async function onBinary(buf) {
    const n = new DataView(buf).getUint32(0);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const blob = new Blob([new Uint8Array(buf, 4 + n)], { type: header.mime });
    if (header.kind === "download") return save(blob, header.filename);
    // colorSpaceConversion 'none': the canvas gets the file's pixel values as they are.
    const bmp = await createImageBitmap(blob, {
      colorSpaceConversion: "none",
      premultiplyAlpha: "none",
    });
    if (header.frame < drawn) {
      bmp.close();
      return;
    }
    drawn = header.frame;
    if (canvas.width !== bmp.width || canvas.height !== bmp.height) {
      canvas.width = bmp.width;
      canvas.height = bmp.height;
    }
    // A frame replaces the last one: cleared first, or a PNG's transparent pixels (a pass, or
    // --background none) would keep what an opaque JPEG frame drew there.
    ctx2d.clearRect(0, 0, canvas.width, canvas.height);
    ctx2d.drawImage(bmp, 0, 0);
    bmp.close();
    const now = performance.now();
    drawTimes.push(now);
    vkp.frames += 1;
    vkp.last = header;
    measure(header, now);
    showState(header.state);
    showStats(header);
    canvas.dispatchEvent(new CustomEvent("vkp-frame", { detail: header }));
  }

  function measure(header, now) {
    const s = header.input;
    if (s == null || !sentAt.has(s)) return;
    const ms = now - sentAt.get(s);
    if (!firstFrame.has(s)) firstFrame.set(s, ms);
    if (header.settled) {
      vkp.latencies.push({ seq: s, frame_ms: firstFrame.get(s), settled_ms: ms });
      if (vkp.latencies.length > 200) vkp.latencies.shift();
      sentAt.delete(s);
      firstFrame.delete(s);
    }
  }

  function save(blob, filename) {
    vkp.lastDownload = blob;
    const url = URL.createObjectURL(blob);
    const a = document.createElement("a");
    a.href = url;
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60000);
    say(`downloaded ${filename} (${blob.size} bytes)`);
  }

  // -- what the page shows ----------------------------------------------------------------------
  const overlay = $("overlay");
  function showOverlay(text) {
    overlay.textContent = text;
    overlay.hidden = false;
  }

  let messageTimer = null;
  function say(text, bad = false) {
    const m = $("message");
    m.textContent = text;
    m.classList.toggle("bad", bad);
    clearTimeout(messageTimer);
    messageTimer = setTimeout(() => (m.textContent = ""), 6000);
  }

  function fmt(v, digits = 1) {
    return v == null ? "\u2013" : v.toFixed(digits);
  }

  function showStats(h) {
    const t = performance.now();
    while (drawTimes.length && drawTimes[0] < t - 1000) drawTimes.shift();
    const lat = vkp.latencies.length ? vkp.latencies[vkp.latencies.length - 1] : null;
    $("stats").textContent =
      `GPU ${fmt(h.gpu_ms)} ms \u00b7 server ${fmt(h.server_ms)} ms ` +
      `(render ${fmt(h.render_ms)}, encode ${fmt(h.encode_ms)}) \u00b7 ` +
      `${drawTimes.length} fps \u00b7 ${h.format.toUpperCase()} ${h.width}\u00d7${h.height} ` +
      `${(h.bytes / 1024).toFixed(0)} KiB` +
      (lat ? ` \u00b7 input \u2192 settled ${fmt(lat.settled_ms, 0)} ms` : "");
  }
  setInterval(() => vkp.last && showStats(vkp.last), 500);

  // Controls the user is moving are left alone until they let go.
  const touched = new Map();
  // (never touched: not busy; performance.now() starts near 0 when the page loads)
  const busy = (el) => touched.has(el) && performance.now() - touched.get(el) < 600;

  function setValue(el, value) {
    if (!busy(el)) el.value = value;
  }

  function stepIndex(scene) {
    if (scene.step_size == null) return 0;
    const n = Math.ceil(1 / scene.step_size - 1e-9);
    const counts = vkp.hello.limits.step_counts;
    let best = 0;
    counts.forEach((c, i) => {
      if (Math.abs(c - n) < Math.abs(counts[best] - n)) best = i;
    });
    return best + 1;
  }

  function showState(state) {
    if (!state) return;
    vkp.state = state;
    const s = state.scene;
    $("title").textContent = state.title;
    document.querySelectorAll("button.mode").forEach((b) => {
      b.classList.toggle("on", !state.grid && Number(b.dataset.mode) === s.mode);
    });
    $("grid").checked = state.grid;
    setValue($("pass"), state.pass);
    setValue($("step"), stepIndex(s));
    $("step-label").textContent = state.step;
    const h = $("height");
    const hs = s.height_scale == null ? 0 : s.height_scale;
    if (hs > Number(h.max)) h.max = String(Math.min(vkp.hello.limits.height_max, hs * 2));
    setValue(h, hs);
    $("height-label").textContent = hs.toFixed(3);
    setValue($("method"), s.method);
    setValue($("shape"), s.shape);
    setValue($("material"), state.material);
    $("specular").checked = s.specular;
    $("surface").checked = s.shading_normal === "surface";
    $("pbr").checked = s.shading === "pbr";
    const envSel = $("environment");
    if (![...envSel.options].some((o) => o.value === s.environment)) {
      envSel.add(new Option(s.environment, s.environment));
    }
    setValue(envSel, s.environment);
    setValue($("exposure"), s.exposure);
    $("exposure-label").textContent = (s.exposure >= 0 ? "+" : "") + s.exposure.toFixed(2);
    // roughness / metallic: null means the material's maps (or the constant) until touched
    for (const f of ["roughness", "metallic"]) {
      if (s[f] != null) setValue($(f), s[f]);
      $(`${f}-label`).textContent = s[f] == null ? "map" : s[f].toFixed(2);
    }
    const size = `${s.width}x${s.height}`;
    const sel = $("size");
    if (![...sel.options].some((o) => o.value === size)) sel.add(new Option(size, size));
    setValue(sel, size);
    const cmd = $("command");
    if (document.activeElement !== cmd) cmd.value = state.command;
  }

  function buildControls(hello) {
    const fill = (sel, values) => {
      sel.replaceChildren(...values.map((v) => new Option(v, v)));
    };
    fill($("material"), hello.materials);
    fill($("method"), hello.methods);
    fill($("shape"), hello.shapes);
    fill($("pass"), hello.passes || ["image"]);
    fill($("environment"), hello.environments || []);
    const sizes = ["320x240", "640x480", "800x600", "1024x768", "1280x720", "1920x1080"];
    fill($("size"), sizes);
    $("step").max = String(hello.limits.step_counts.length);
    const table = $("help-table");
    table.replaceChildren(
      ...hello.keys.map(([k, v]) => {
        const tr = document.createElement("tr");
        const th = document.createElement("th");
        const td = document.createElement("td");
        th.textContent = k;
        td.textContent = v;
        tr.append(th, td);
        return tr;
      }),
    );
  }

  // -- input: keys ------------------------------------------------------------------------------
  function keyName(e) {
    const m = /^Numpad([0-9])$/.exec(e.code || "");
    if (m) return "KP_" + m[1];
    const named = { ArrowLeft: "LEFT", ArrowRight: "RIGHT", ArrowUp: "UP", ArrowDown: "DOWN",
      Tab: "TAB", F1: "F1" };
    if (named[e.key]) return named[e.key];
    const d = /^Digit([0-9])$/.exec(e.code || ""); // Shift+1 is '!' in e.key
    if (d) return d[1];
    return e.key && e.key.length === 1 ? e.key.toUpperCase() : null;
  }

  document.addEventListener("keydown", (e) => {
    const t = e.target;
    if (t instanceof HTMLInputElement || t instanceof HTMLSelectElement) return; // its own keys
    if (e.ctrlKey || e.metaKey || e.altKey) return; // the browser's shortcuts
    const name = keyName(e);
    if (!name || !keyNames.has(name)) return;
    e.preventDefault();
    send({ type: "key", key: name, shift: e.shiftKey, repeat: e.repeat });
  });

  // -- input: pointer (frame pixels, as view's window pixels) ---------------------------------
  function framePos(e) {
    const r = canvas.getBoundingClientRect();
    return {
      x: ((e.clientX - r.left) * canvas.width) / Math.max(1, r.width),
      y: ((e.clientY - r.top) * canvas.height) / Math.max(1, r.height),
    };
  }

  let dragging = false;
  let pendingMove = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("mousedown", (e) => {
    if (e.button !== 0 && e.button !== 2) return;
    e.preventDefault();
    if (document.activeElement && document.activeElement.blur) document.activeElement.blur();
    const p = framePos(e);
    dragging = true;
    send({ type: "button", button: e.button === 2 ? "right" : "left", pressed: true,
      x: p.x, y: p.y, shift: e.shiftKey });
  });
  window.addEventListener("mousemove", (e) => {
    if (!dragging) return;
    const first = pendingMove === null;
    pendingMove = framePos(e);
    if (first) {
      requestAnimationFrame(() => {
        const p = pendingMove;
        pendingMove = null;
        if (p && dragging) send({ type: "cursor", x: p.x, y: p.y });
      });
    }
  });
  window.addEventListener("mouseup", (e) => {
    if (!dragging) return;
    dragging = false;
    const p = framePos(e);
    if (pendingMove) {
      send({ type: "cursor", x: pendingMove.x, y: pendingMove.y });
      pendingMove = null;
    }
    send({ type: "button", button: e.button === 2 ? "right" : "left", pressed: false,
      x: p.x, y: p.y });
  });
  canvas.addEventListener(
    "wheel",
    (e) => {
      e.preventDefault();
      const per = e.deltaMode === 1 ? 3 : e.deltaMode === 2 ? 1 : 100; // lines / pages / px
      const dy = Math.max(-10, Math.min(10, -e.deltaY / per));
      if (dy) send({ type: "scroll", dy });
    },
    { passive: false },
  );

  // -- input: the panel -------------------------------------------------------------------------
  const set = (fields) => send({ type: "set", fields });
  const touch = (el) => touched.set(el, performance.now());

  document.querySelectorAll("button.mode").forEach((b) =>
    b.addEventListener("click", () => {
      if (vkp.state && vkp.state.grid) send({ type: "grid", on: false });
      set({ mode: Number(b.dataset.mode) });
      b.blur();
    }),
  );
  $("grid").addEventListener("change", (e) => send({ type: "grid", on: e.target.checked }));
  $("step").addEventListener("input", (e) => {
    touch(e.target);
    const i = Number(e.target.value);
    set({ step_size: i === 0 ? null : 1 / vkp.hello.limits.step_counts[i - 1] });
  });
  $("height").addEventListener("input", (e) => {
    touch(e.target);
    set({ height_scale: Number(e.target.value) });
  });
  $("method").addEventListener("change", (e) => {
    touch(e.target);
    set({ method: e.target.value });
  });
  $("shape").addEventListener("change", (e) => {
    touch(e.target);
    set({ shape: e.target.value });
  });
  $("material").addEventListener("change", (e) => {
    touch(e.target);
    send({ type: "material", name: e.target.value });
  });
  $("pass").addEventListener("change", (e) => {
    touch(e.target);
    send({ type: "pass", name: e.target.value });
  });
  $("download-passes").addEventListener("click", (e) => {
    send({ type: "download", passes: "all" });
    e.target.blur();
  });
  $("specular").addEventListener("change", (e) => set({ specular: e.target.checked }));
  $("surface").addEventListener("change", (e) =>
    set({ shading_normal: e.target.checked ? "surface" : "bumped" }),
  );
  $("pbr").addEventListener("change", (e) => set({ shading: e.target.checked ? "pbr" : "lab" }));
  $("environment").addEventListener("change", (e) => {
    touch(e.target);
    set({ environment: e.target.value });
  });
  for (const f of ["exposure", "roughness", "metallic"]) {
    $(f).addEventListener("input", (e) => {
      touch(e.target);
      set({ [f]: Number(e.target.value) });
    });
  }
  $("size").addEventListener("change", (e) => {
    touch(e.target);
    const [w, h] = e.target.value.split("x").map(Number);
    set({ width: w, height: h });
  });
  $("download").addEventListener("click", (e) => {
    send({ type: "download" });
    e.target.blur();
  });
  $("reset").addEventListener("click", (e) => {
    send({ type: "reset" });
    e.target.blur();
  });
  $("help-button").addEventListener("click", (e) => {
    send({ type: "key", key: "H" });
    e.target.blur();
  });
  $("help").addEventListener("click", () => ($("help").hidden = true));
  // After a pick, keys go back to the lab (a focused menu or checkbox would take them).
  for (const id of ["method", "shape", "material", "size", "grid", "pass", "specular",
    "surface", "pbr", "environment"]) {
    $(id).addEventListener("change", (e) => e.target.blur());
  }
  document.addEventListener("keydown", (e) => {
    if (e.key === "Escape") $("help").hidden = true;
  });
  $("copy").addEventListener("click", async () => {
    const cmd = $("command");
    try {
      await navigator.clipboard.writeText(cmd.value);
    } catch {
      cmd.select();
      document.execCommand("copy"); // plain-http pages on a LAN address have no clipboard API
    }
    say("command line copied");
  });

  connect();
})();
