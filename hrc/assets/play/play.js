// hrc play: the page. meshcat's viewer draws the cell from the commands the server forwards;
// the mouse over the table is the worker's hand (a raycast from the three.js camera onto a fixed
// horizontal plane above the table); the server runs the trial loop and answers with states.
// Frames: base (x ahead of Baxter, y left, z up). meshcat's scene is rotated by -90 deg about x,
// so a base point (x, y, z) is the three.js world point (x, z, -y).
// Cost (issue 29): the page does its work once per animation frame, not once per message: a state
// is shown (screen, overlay) at the next frame, the overlay's rings are projected only when the
// camera or the window changes, the face's picture is set only when the expression changes, and the
// moving parts come as one binary block of poses applied straight to their three.js nodes.
(function () {
  "use strict";
  const THREE = MeshCat.THREE;
  const pane = document.getElementById("meshcat-pane");
  // Software WebGL (SwiftShader, llvmpipe: no GPU) computes every pixel on the CPU. There the viewer's
  // context is made without antialiasing (half of a frame's cost in software), and the page draws at a
  // lower resolution while its frames come slower than MIN_FPS (adapt, below). With a GPU nothing changes.
  const SOFTWARE = (() => {
    try {
      const gl = document.createElement("canvas").getContext("webgl");
      const ext = gl && gl.getExtension("WEBGL_debug_renderer_info");
      const name = ext ? String(gl.getParameter(ext.UNMASKED_RENDERER_WEBGL)) : "";
      const lose = gl && gl.getExtension("WEBGL_lose_context");
      if (lose) lose.loseContext();
      return /swiftshader|llvmpipe|softpipe|software/i.test(name);
    } catch (e) { return false; }
  })();
  const getContext = HTMLCanvasElement.prototype.getContext;
  if (SOFTWARE) HTMLCanvasElement.prototype.getContext = function (kind, attrs) {
    return getContext.call(this, kind, Object.assign({}, attrs || {}, { antialias: false }));
  };
  const viewer = new MeshCat.Viewer(pane);
  HTMLCanvasElement.prototype.getContext = getContext;
  viewer.controls.enabled = false;          // the camera stays over the table: the mouse is the hand
  const $ = (id) => document.getElementById(id);
  const svg = $("overlay");
  let init = null, state = null, status = "connecting", sceneMessages = 0, saved = null, lastError = null;
  let done = null, renders = 0, poseFrames = 0, shown = null, faceShown = "happy";

  const render0 = viewer.render.bind(viewer);   // count what the page draws (the browser tests read it)
  viewer.render = () => { renders += 1; render0(); };

  const ws = new WebSocket(`ws://${location.host}/ws`);
  ws.binaryType = "arraybuffer";
  const send = (msg) => { if (ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg)); };

  function applyCommands(bytes) {            // 4-byte big-endian length, then one msgpack command, repeated
    const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    let o = 0;
    while (o + 4 <= bytes.length) {
      const n = dv.getUint32(o);
      o += 4;
      viewer.handle_command_bytearray(bytes.slice(o, o + n));
      o += n;
    }
    sceneMessages += 1;
  }

  // A pose block: "HRCP", a uint32 n (little-endian), then n 4x4 poses as 16 float32 each (column-major,
  // three.js's Matrix4.fromArray), one per path of init.pose_paths, in that order.
  const POSE_MAGIC = 0x48524350;
  let poseNodes = null;
  function applyPoses(buf) {
    const dv = new DataView(buf);
    const n = dv.getUint32(4, true);
    if (!poseNodes || n !== poseNodes.length || buf.byteLength !== 8 + 64 * n) return;
    const m = new Float32Array(16);
    for (let i = 0; i < n; i++) {
      for (let j = 0; j < 16; j++) m[j] = dv.getFloat32(8 + 64 * i + 4 * j, true);
      poseNodes[i].set_transform(m);
    }
    viewer.set_dirty();
    poseFrames += 1;
  }

  function onBinary(buf) {
    if (buf.byteLength >= 8 && new DataView(buf).getUint32(0) === POSE_MAGIC) applyPoses(buf);
    else applyCommands(new Uint8Array(buf));
  }

  ws.onmessage = (ev) => {
    if (typeof ev.data !== "string") { onBinary(ev.data); return; }
    const msg = JSON.parse(ev.data);
    if (msg.type === "init") onInit(msg);
    else if (msg.type === "state") onState(msg);
    else if (msg.type === "status") { status = msg.status; showDialogs(); }
    else if (msg.type === "done") onDone(msg);
    else if (msg.type === "saved") onSaved(msg);
    else if (msg.type === "error") onError(msg.message);
  };
  ws.onclose = () => { if (status !== "saved") onError("the connection to hrc play was closed"); };

  // ---------------------------------------------------------------- geometry
  let paneRect = null;                       // the canvas's place on the screen, read once per resize
  function rect() { return paneRect || (paneRect = viewer.renderer.domElement.getBoundingClientRect()); }
  function camera() {                        // the camera's own chain only, not the whole scene's matrices
    viewer.camera.updateWorldMatrix(true, false);
    return viewer.camera;
  }

  function project(x, y, z, cam, r) {        // the pixel (client coordinates) of base point (x, y, z)
    const v = new THREE.Vector3(x, z, -y).project(cam);
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  }

  function tableToScreen(x, y, z) {
    return project(x, y, z === undefined ? init.plane_z : z, camera(), rect());
  }

  const raycaster = new THREE.Raycaster();
  function screenToTable(cx, cy) {           // the point of the hand's plane under pixel (cx, cy), or null
    const r = rect();
    const ndc = new THREE.Vector2((cx - r.left) / r.width * 2 - 1, -((cy - r.top) / r.height) * 2 + 1);
    raycaster.setFromCamera(ndc, camera());
    const hit = new THREE.Vector3();
    const plane = new THREE.Plane(new THREE.Vector3(0, 1, 0), -init.plane_z);
    if (raycaster.ray.intersectPlane(plane, hit) === null) return null;
    return [hit.x, -hit.z];
  }

  // ---------------------------------------------------------------- the hand
  // Moves are sent at most every MOVE_GAP_MS (the loop reads the mouse once a 10 ms tick): the first
  // move of a burst at once, the last one of it when the gap has passed, so the hand ends where the mouse is.
  const MOVE_GAP_MS = 20;
  let lastMoveSent = -Infinity, moveTimer = null, moveAt = null;
  function flushMove() {
    moveTimer = null;
    if (moveAt === null) return;
    send({ type: "move", x: moveAt[0], y: moveAt[1] });
    moveAt = null;
    lastMoveSent = performance.now();
  }
  pane.addEventListener("mousemove", (e) => {
    if (!init) return;
    const p = screenToTable(e.clientX, e.clientY);
    if (!p) return;
    moveAt = p;
    const wait = lastMoveSent + MOVE_GAP_MS - performance.now();
    if (wait <= 0) flushMove();
    else if (moveTimer === null) moveTimer = setTimeout(flushMove, wait);
  });
  pane.addEventListener("click", (e) => {
    if (!init) return;
    const p = screenToTable(e.clientX, e.clientY);
    if (!p) return;
    moveAt = null;                           // the click carries the point
    send({ type: "click", x: p[0], y: p[1] });
  });
  pane.addEventListener("wheel", (e) => {    // C1: Baxter's wrist wheel (never the camera's zoom)
    e.preventDefault();
    e.stopPropagation();
    if (init && !init.autonomous && e.deltaY !== 0) send({ type: "wheel", clicks: e.deltaY < 0 ? 1 : -1 });
  }, { passive: false, capture: true });

  // ---------------------------------------------------------------- the overlay: targets and the progress ring
  const RING_POINTS = 48;
  function circle(cx, cy, radius, from, to, cam, r) {
    const pts = [];
    const n = Math.max(1, Math.round(RING_POINTS * (to - from)));
    for (let i = 0; i <= n; i++) {
      const a = 2 * Math.PI * (from + (to - from) * i / n) - Math.PI / 2;
      pts.push(project(cx + radius * Math.sin(a), cy + radius * Math.cos(a), init.plane_z, cam, r)
        .map((v) => v.toFixed(1)).join(","));
    }
    return pts.join(" ");
  }

  let overlayKey = null;                     // what the overlay shows now: redrawn only when that changes
  function drawOverlay() {
    if (!init) return;
    const cam = camera(), r = rect();
    const ph = state ? state.phase : "reach_out";
    const turn = state && ph === "assemble" && state.assembly > 0
      ? Math.max(1, Math.round(Math.min(state.assembly, 1) * RING_POINTS)) / RING_POINTS : 0;   // one ring segment
    const key = [ph, turn, r.left, r.top, r.width, r.height, ...cam.matrixWorld.elements,
                 ...cam.projectionMatrix.elements].join(" ");
    if (key === overlayKey) return;
    overlayKey = key;
    const items = [];
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    const ring = (c, rad, color, width, from, to) => {
      const pts = circle(c[0], c[1], rad, from, to, cam, r);
      for (const xy of pts.split(" ")) {
        const [x, y] = xy.split(",").map(Number);
        x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
      }
      return `<polyline points="${pts}" fill="none" stroke="${color}" stroke-width="${width}"/>`;
    };
    items.push(ring(init.bin, init.bin_radius, ph === "reach_out" ? "#6a51a3" : "#bcbddc", ph === "reach_out" ? 4 : 1.5, 0, 1));
    const atWs = ph === "reach_back" || ph === "assemble" || ph === "wait";
    items.push(ring(init.ws, init.ws_radius, atWs ? "#e6550d" : "#fdae6b", atWs ? 3 : 1.5, 0, 1));
    if (turn > 0) items.push(ring(init.ws, init.ws_radius * 0.8, "#31a354", 7, 0, turn));
    // the overlay covers only the rings' box (a full-window layer would be composited over every pixel
    // each frame); its viewBox keeps the points in client coordinates
    const m = 8;
    x0 -= m; y0 -= m; x1 += m; y1 += m;
    Object.assign(svg.style, { left: `${x0}px`, top: `${y0}px`, width: `${x1 - x0}px`, height: `${y1 - y0}px` });
    svg.setAttribute("viewBox", `${x0} ${y0} ${x1 - x0} ${y1 - y0}`);
    svg.innerHTML = items.join("");
  }

  // ---------------------------------------------------------------- the information screen (chapter 08)
  function onInit(msg) {
    init = msg;
    poseNodes = (msg.pose_paths || []).map((p) => viewer.scene_tree.find(p.split("/").filter((x) => x.length > 0)));
    status = msg.status;
    $("title").textContent = `${msg.condition} (${msg.label})`;
    $("bars").innerHTML = msg.screen.map((q) =>
      `<div class="bar"><span class="label">${q.label}</span><span class="track"><span class="fill" id="fill-${q.key}"
       style="background:${q.color}"></span></span><span class="value" id="val-${q.key}">-</span></div>`).join("");
    $("face").hidden = !msg.faces;
    if (msg.faces) $("face").src = "data:image/png;base64," + msg.face_png.happy;
    const how = [
      "Move the mouse over the table: it is your hand, a little above the table top.",
      `For each of the ${msg.N_p} console${msg.N_p > 1 ? "s" : ""}: click in the purple bin to grab a face plate, click on the orange ring ` +
      "to put it down, then, for each part the robot brings, hold your hand in the ring until the green ring closes " +
      `(${msg.assembly_time.toFixed(0)} s a console).`,
      msg.autonomous ? "The robot sets its own speed." :
        "The mouse wheel is Baxter's wrist wheel: it sets the robot's speed v (up: faster).",
      msg.faces ? "Baxter's face tells you how it feels; its eyes follow your hand." : "",
      `If your hand comes within ${(100 * msg.L_S).toFixed(0)} cm of the gripper the robot stops (protective stop).`,
    ];
    $("start-text").innerHTML = how.filter((s) => s).map((s) => `<p>${s}</p>`).join("");
    buildForm(msg.form);
    showDialogs();
    drawOverlay();
  }

  const HELP = {
    reach_out: "Grab a face plate: click in the purple bin.",
    reach_back: "Bring it to the orange ring and click there.",
    wait: "Wait for the robot's part (keep clear of the gripper).",
    assemble: "Assemble: hold your hand in the ring until the green ring closes.",
    done: "All consoles assembled.",
  };

  const STOP_TEXT = {
    "hand too close": "your hand is too close to the gripper",
    "tracking lost": "the motion capture lost your hand (the robot cannot see it); keep moving normally",
  };

  function setText(el, text) { if (el && el.textContent !== text) el.textContent = text; }

  function onState(msg) {                    // kept; shown at the next animation frame (showState)
    state = msg;
    status = "running";
    showDialogs();
  }

  function showState() {                     // the newest state on the screen; only what changed is touched
    const msg = state;
    shown = msg;
    for (const q of init.screen) {
      const v = msg[q.key];
      const full = (q.key === "S_H" || q.key === "S_R") ? init.N_p : 1;   // progress counts products
      const f = $(`fill-${q.key}`);
      const width = `${(100 * Math.min(Math.max(v / full, 0), 1)).toFixed(1)}%`;
      if (f && f.style.width !== width) f.style.width = width;
      setText($(`val-${q.key}`), v.toFixed(2));
    }
    setText($("parts"), `t = ${msg.t.toFixed(1)} s   current part: ${msg.part_current}   next: ${msg.part_next}` +
      (!init.autonomous ? `   wheel v = ${msg.wheel.toFixed(1)}` : ""));
    if ($("stop").hidden !== !msg.stop) $("stop").hidden = !msg.stop;
    if (msg.stop) setText($("stop"), "PROTECTIVE STOP: " + (STOP_TEXT[msg.stop_reason] || STOP_TEXT["hand too close"]));
    if (init.faces && faceShown !== msg.expression) {
      faceShown = msg.expression;
      $("face").src = "data:image/png;base64," + init.face_png[msg.expression];
    }
    setText($("help"), `Console ${Math.min(msg.products_done + 1, init.N_p)} of ${init.N_p}. ` + (HELP[msg.phase] || ""));
    drawOverlay();
  }

  // Resolution: while the trial runs, every ADAPT_MS the page looks at how many animation frames came;
  // fewer than MIN_FPS a second, it draws at a lower pixel ratio (3/4 each time, down to MIN_RATIO).
  const MIN_FPS = 30, ADAPT_MS = 1000, MIN_RATIO = 0.5;
  let adaptFrom = null, adaptFrames = 0;
  function adapt(now) {
    if (status !== "running") { adaptFrom = null; return; }
    adaptFrames += 1;
    if (adaptFrom === null) { adaptFrom = now; adaptFrames = 0; return; }
    if (now - adaptFrom < ADAPT_MS) return;
    const fps = adaptFrames / ((now - adaptFrom) / 1000);
    const ratio = viewer.renderer.getPixelRatio();
    if (fps < MIN_FPS && ratio > MIN_RATIO) {
      viewer.renderer.setPixelRatio(Math.max(MIN_RATIO, ratio * 0.75));
      viewer.set_dirty();
    }
    adaptFrom = now;
    adaptFrames = 0;
  }

  // The screen's numbers change every state; they are redrawn at most every NUMBERS_MS (each redraw is
  // a new picture of the panel), while a stop, a new face or a new phase is shown on the next frame.
  const NUMBERS_MS = 100;
  let numbersAt = -Infinity;
  function urgent(a, b) {
    return !b || a.stop !== b.stop || a.stop_reason !== b.stop_reason || a.expression !== b.expression ||
      a.phase !== b.phase || a.products_done !== b.products_done;
  }

  function onFrame(now) {                    // once per animation frame: the newest state, if not yet shown
    if (init && state && state !== shown && (now - numbersAt >= NUMBERS_MS || urgent(state, shown))) {
      numbersAt = now;
      showState();
    }
    if (SOFTWARE) adapt(now);
    requestAnimationFrame(onFrame);
  }
  requestAnimationFrame(onFrame);

  // ---------------------------------------------------------------- start, the form, saving
  function showDialogs() {
    $("start-box").hidden = status !== "ready";
    $("form").hidden = status !== "form";
    $("saved").hidden = status !== "saved";
  }
  $("start").addEventListener("click", () => send({ type: "start" }));

  function buildForm(form) {
    $("ratings").innerHTML = form.ratings.map((r) => {
      const opts = [];
      for (let v = r.lo; v <= r.hi; v++)
        opts.push(`<label><input type="radio" name="rating-${r.key}" value="${v}">${v}</label>`);
      return `<div class="question" data-key="${r.key}"><div>${r.question}</div>
        <div class="scale"><span>${r.low}</span>${opts.join("")}<span>${r.high}</span></div></div>`;
    }).join("");
    $("instruments").innerHTML = form.instruments.map((i) =>
      `<div class="instrument"><label>${i.name} (${i.lo}-${i.hi}; ${i.scoring})
        <input type="number" id="ins-${i.key}" data-key="${i.key}" min="${i.lo}" max="${i.hi}" step="any"></label></div>`).join("");
  }

  function answers() {
    const ratings = {}, instruments = {}, missing = [];
    for (const r of init.form.ratings) {
      const el = document.querySelector(`input[name="rating-${r.key}"]:checked`);
      if (el) ratings[r.key] = parseInt(el.value, 10); else missing.push(r.key);
    }
    for (const i of init.form.instruments) {
      const v = $(`ins-${i.key}`).value;
      instruments[i.key] = v === "" ? null : Number(v);
    }
    return { ratings, instruments, missing };
  }

  $("form").addEventListener("submit", (e) => {
    e.preventDefault();
    const a = answers();
    if (a.missing.length) { $("form-error").textContent = "Please answer every rating (" + a.missing.join(", ") + ")."; return; }
    $("form-error").textContent = "";
    send({ type: "submit", ratings: a.ratings, instruments: a.instruments });
  });

  function stopText(msg) {
    const c = msg.stop_counts || {};
    const n = (c["hand too close"] || 0) + (c["tracking lost"] || 0);
    if (!n) return "no protective stop";
    const parts = [];
    if (c["hand too close"]) parts.push(`${c["hand too close"]} because your hand came too close`);
    if (c["tracking lost"]) parts.push(`${c["tracking lost"]} because the motion capture lost your hand`);
    return `${n} protective stop${n > 1 ? "s" : ""} (${parts.join(", ")})`;
  }

  function onDone(msg) {
    done = msg;
    status = msg.status;
    const m = msg.measures;
    $("summary").innerHTML = `<p>${m.finished ? "Finished" : "Stopped"}: the robot averaged v = ${m.v_avg.toFixed(2)}, ` +
      `you assembled in ${m.assembly_time_s.toFixed(1)} s, ${stopText(msg)}.</p>`;
    showDialogs();
  }

  function onSaved(msg) {
    saved = msg;
    status = msg.status;
    $("saved").innerHTML = "<h1>Saved</h1><p>" + msg.files.map((f) => `<code>${f}</code>`).join("<br>") +
      "</p><p>You can close this tab.</p>";
    showDialogs();
  }

  function onError(message) {
    lastError = message;
    if (status === "form") $("form-error").textContent = message;
    else { $("error").hidden = false; $("error").textContent = message; }
  }

  window.addEventListener("resize", () => { paneRect = null; drawOverlay(); });

  // ---------------------------------------------------------------- for the browser tests
  window.hrcPlay = {
    tableToScreen, screenToTable,
    ready: () => init !== null && sceneMessages > 0,
    init: () => init, state: () => state, status: () => status, done: () => done, saved: () => saved,
    lastError: () => lastError, sceneMessages: () => sceneMessages,
    renders: () => renders, poseFrames: () => poseFrames, software: () => SOFTWARE,
    pixelRatio: () => viewer.renderer.getPixelRatio(),
  };
})();
