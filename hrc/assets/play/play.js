// hrc play: the page. meshcat's viewer draws the cell from the commands the server forwards;
// the mouse over the table is the worker's hand (a raycast from the three.js camera onto a fixed
// horizontal plane above the table); the server runs the trial loop and answers with states.
// Frames: base (x ahead of Baxter, y left, z up). meshcat's scene is rotated by -90 deg about x,
// so a base point (x, y, z) is the three.js world point (x, z, -y).
(function () {
  "use strict";
  const THREE = MeshCat.THREE;
  const pane = document.getElementById("meshcat-pane");
  const viewer = new MeshCat.Viewer(pane);
  viewer.controls.enabled = false;          // the camera stays over the table: the mouse is the hand
  const $ = (id) => document.getElementById(id);
  const svg = $("overlay");
  let init = null, state = null, status = "connecting", sceneMessages = 0, saved = null, lastError = null;
  let done = null;

  const ws = new WebSocket(`ws://${location.host}/ws`);
  ws.binaryType = "arraybuffer";
  const send = (msg) => { if (ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg)); };

  function applyScene(bytes) {               // 4-byte big-endian length, then one msgpack command, repeated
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

  ws.onmessage = (ev) => {
    if (typeof ev.data !== "string") { applyScene(new Uint8Array(ev.data)); return; }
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
  function rect() { return viewer.renderer.domElement.getBoundingClientRect(); }
  function camera() { viewer.scene.updateMatrixWorld(true); viewer.camera.updateMatrixWorld(true); return viewer.camera; }

  function tableToScreen(x, y, z) {          // the pixel (client coordinates) of base point (x, y, z)
    const v = new THREE.Vector3(x, z === undefined ? init.plane_z : z, -y).project(camera());
    const r = rect();
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  }

  function screenToTable(cx, cy) {           // the point of the hand's plane under pixel (cx, cy), or null
    const r = rect();
    const ndc = new THREE.Vector2((cx - r.left) / r.width * 2 - 1, -((cy - r.top) / r.height) * 2 + 1);
    const rc = new THREE.Raycaster();
    rc.setFromCamera(ndc, camera());
    const hit = new THREE.Vector3();
    const plane = new THREE.Plane(new THREE.Vector3(0, 1, 0), -init.plane_z);
    if (rc.ray.intersectPlane(plane, hit) === null) return null;
    return [hit.x, -hit.z];
  }

  // ---------------------------------------------------------------- the hand
  pane.addEventListener("mousemove", (e) => {
    if (!init) return;
    const p = screenToTable(e.clientX, e.clientY);
    if (p) send({ type: "move", x: p[0], y: p[1] });
  });
  pane.addEventListener("click", (e) => {
    if (!init) return;
    const p = screenToTable(e.clientX, e.clientY);
    if (p) send({ type: "click", x: p[0], y: p[1] });
  });
  pane.addEventListener("wheel", (e) => {    // C1: Baxter's wrist wheel (never the camera's zoom)
    e.preventDefault();
    e.stopPropagation();
    if (init && !init.autonomous && e.deltaY !== 0) send({ type: "wheel", clicks: e.deltaY < 0 ? 1 : -1 });
  }, { passive: false, capture: true });

  // ---------------------------------------------------------------- the overlay: targets and the progress ring
  function circle(cx, cy, radius, from, to) {
    const pts = [];
    const n = 48;
    for (let i = 0; i <= n; i++) {
      const a = 2 * Math.PI * (from + (to - from) * i / n) - Math.PI / 2;
      pts.push(tableToScreen(cx + radius * Math.sin(a), cy + radius * Math.cos(a)).map((v) => v.toFixed(1)).join(","));
    }
    return pts.join(" ");
  }

  function drawOverlay() {
    if (!init) return;
    const ph = state ? state.phase : "reach_out";
    const items = [];
    const ring = (c, r, color, width, from, to) =>
      `<polyline points="${circle(c[0], c[1], r, from, to)}" fill="none" stroke="${color}" stroke-width="${width}"/>`;
    items.push(ring(init.bin, init.bin_radius, ph === "reach_out" ? "#6a51a3" : "#bcbddc", ph === "reach_out" ? 4 : 1.5, 0, 1));
    const atWs = ph === "reach_back" || ph === "assemble" || ph === "wait";
    items.push(ring(init.ws, init.ws_radius, atWs ? "#e6550d" : "#fdae6b", atWs ? 3 : 1.5, 0, 1));
    if (state && ph === "assemble" && state.assembly > 0)
      items.push(ring(init.ws, init.ws_radius * 0.8, "#31a354", 7, 0, Math.min(state.assembly, 1)));
    svg.innerHTML = items.join("");
  }

  // ---------------------------------------------------------------- the information screen (chapter 08)
  function onInit(msg) {
    init = msg;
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

  function onState(msg) {
    state = msg;
    status = "running";
    for (const q of init.screen) {
      const v = msg[q.key];
      const full = (q.key === "S_H" || q.key === "S_R") ? init.N_p : 1;   // progress counts products
      const f = $(`fill-${q.key}`);
      if (f) f.style.width = `${100 * Math.min(Math.max(v / full, 0), 1)}%`;
      const t = $(`val-${q.key}`);
      if (t) t.textContent = v.toFixed(2);
    }
    $("parts").textContent = `t = ${msg.t.toFixed(1)} s   current part: ${msg.part_current}   next: ${msg.part_next}` +
      (!init.autonomous ? `   wheel v = ${msg.wheel.toFixed(1)}` : "");
    $("stop").hidden = !msg.stop;
    if (msg.stop) $("stop").textContent = "PROTECTIVE STOP: " + (STOP_TEXT[msg.stop_reason] || STOP_TEXT["hand too close"]);
    if (init.faces) $("face").src = "data:image/png;base64," + init.face_png[msg.expression];
    $("help").textContent = `Console ${Math.min(msg.products_done + 1, init.N_p)} of ${init.N_p}. ` + (HELP[msg.phase] || "");
    showDialogs();
    drawOverlay();
  }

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

  window.addEventListener("resize", drawOverlay);

  // ---------------------------------------------------------------- for the browser tests
  window.hrcPlay = {
    tableToScreen, screenToTable,
    ready: () => init !== null && sceneMessages > 0,
    init: () => init, state: () => state, status: () => status, done: () => done, saved: () => saved,
    lastError: () => lastError, sceneMessages: () => sceneMessages,
  };
})();
