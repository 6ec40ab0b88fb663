// The page of `snake-cosim view`: a snake run's scene on a canvas, linked to time plots.
// Self-contained (no library, no network): the data is the JSON of the script element viewer-data,
// each column a base64 string of little-endian float64 (the values exactly as the result holds
// them). Drawing decimates the plots to two values (min, max) per pixel column; the values shown
// at the cursor are always the samples themselves.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("viewer-data").textContent);
  // per run: its links' two alternating colours and its head's (the main run's head is red)
  const RUN_COLOURS = [["#1f4e99", "#3f7fd9", "#e00000"], ["#c0561b", "#ef8a3a", "#7a1fc0"]];
  const SERIES_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    "#bcbd22", "#7f7f7f", "#ff7f0e"];
  const errors = [];
  window.addEventListener("error", (e) => errors.push(String(e.message)));

  function decode(text) {
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float64Array(bytes.buffer);
  }

  const runs = DATA.runs.map((r) => {
    const cols = {};
    for (const [name, text] of Object.entries(r.columns)) cols[name] = decode(text);
    return { label: r.label, scene: r.scene, units: r.units || {}, cols: cols, t: cols.time };
  });
  const tMin = Math.min(...runs.map((r) => r.t[0]));
  const tMax = Math.max(...runs.map((r) => r.t[r.t.length - 1]));
  const state = { time: tMin, playing: false, speed: 1, follow: false, frames: 0, wall: null,
    cam: { x: 0, y: 0, scale: 40 }, drawnBodies: 0, heads: [] };

  // ---------------------------------------------------------------- time
  function indexAt(run, time) {         // the last sample at or before time (the first before it)
    const t = run.t;
    if (time <= t[0]) return 0;
    if (time >= t[t.length - 1]) return t.length - 1;
    let lo = 0, hi = t.length - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (t[mid] <= time + 1e-12) lo = mid; else hi = mid;
    }
    return lo;
  }

  function setTime(time) {
    state.time = Math.min(Math.max(time, tMin), tMax);
    const slider = document.getElementById("slider");
    slider.value = String(indexAt(runs[0], state.time));
    draw();
  }

  function stepFrame(direction) {
    const run = runs[0], i = indexAt(run, state.time) + direction;
    setTime(run.t[Math.min(Math.max(i, 0), run.t.length - 1)]);
  }

  function tick(now) {
    if (!state.playing) return;
    if (state.wall !== null) {
      const next = state.time + (now - state.wall) / 1000 * state.speed;
      if (next >= tMax) { state.playing = false; syncPlay(); }
      setTime(next);
    }
    state.wall = now;
    requestAnimationFrame(tick);
  }

  function play() {
    if (state.time >= tMax) state.time = tMin;
    state.playing = true; state.wall = null; syncPlay(); requestAnimationFrame(tick);
  }
  function pause() { state.playing = false; syncPlay(); }
  function syncPlay() { document.getElementById("play").textContent = state.playing ? "pause" : "play"; }

  // ---------------------------------------------------------------- the scene
  const sceneCanvas = document.getElementById("scene");

  function canvasSize(canvas) {
    const rect = canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(rect.width)), h = Math.max(1, Math.round(rect.height));
    if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
      canvas.width = Math.round(w * ratio); canvas.height = Math.round(h * ratio);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    return { ctx: ctx, w: w, h: h };
  }

  function worldToScreen(x, y) {
    const w = sceneCanvas.getBoundingClientRect().width, h = sceneCanvas.getBoundingClientRect().height;
    return [w / 2 + (x - state.cam.x) * state.cam.scale, h / 2 - (y - state.cam.y) * state.cam.scale];
  }

  function linkEnds(run, i) {            // [[x, y] tail .. head]: the n + 1 ends of the links
    const n = run.scene.links, half = run.scene.half_lengths, ends = [];
    for (let j = 1; j <= n; j++) {
      const x = run.cols["plant.x[" + j + "]"][i], y = run.cols["plant.y[" + j + "]"][i];
      const th = run.cols["plant.theta[" + j + "]"][i], l = half[j - 1];
      if (j === 1) ends.push([x - l * Math.cos(th), y - l * Math.sin(th)]);
      ends.push([x + l * Math.cos(th), y + l * Math.sin(th)]);
    }
    return ends;
  }

  function fitView() {
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const run of runs) {
      for (let j = 1; j <= run.scene.links; j++) {
        for (const v of run.cols["plant.x[" + j + "]"]) { if (v < x0) x0 = v; if (v > x1) x1 = v; }
        for (const v of run.cols["plant.y[" + j + "]"]) { if (v < y0) y0 = v; if (v > y1) y1 = v; }
      }
    }
    const { w, h } = canvasSize(sceneCanvas), margin = 1.5;
    state.cam.x = (x0 + x1) / 2; state.cam.y = (y0 + y1) / 2;
    state.cam.scale = Math.min(w / (x1 - x0 + 2 * margin), h / (y1 - y0 + 2 * margin));
  }

  function drawGround(ctx, scene) {
    const s = state.cam.scale;
    for (const [xa, xb, ya, yb] of scene.patches) {
      const [px, py] = worldToScreen(xa, yb);
      ctx.fillStyle = "rgba(120, 170, 90, 0.25)";
      ctx.fillRect(px, py, (xb - xa) * s, (yb - ya) * s);
    }
    ctx.fillStyle = "#8b5a2b";
    for (const [x, y, r] of scene.pegs) {
      const [px, py] = worldToScreen(x, y);
      ctx.beginPath(); ctx.arc(px, py, Math.max(1, r * s), 0, 2 * Math.PI); ctx.fill();
    }
    if (scene.path) {
      ctx.strokeStyle = "#888"; ctx.lineWidth = 1.5; ctx.setLineDash([6, 4]);
      polyline(ctx, scene.path.points); ctx.setLineDash([]);
      ctx.fillStyle = "#555";
      for (const [x, y] of scene.path.waypoints) {
        const [px, py] = worldToScreen(x, y); ctx.fillRect(px - 3, py - 3, 6, 6);
      }
    }
  }

  function polyline(ctx, points) {
    ctx.beginPath();
    points.forEach(([x, y], k) => { const [px, py] = worldToScreen(x, y); if (k) ctx.lineTo(px, py); else ctx.moveTo(px, py); });
    ctx.stroke();
  }

  function drawTrail(ctx, run, i, colour) {
    const wx = run.cols["plant.w_x"], wy = run.cols["plant.w_y"];
    if (!wx || !wy) return;
    const step = Math.max(1, Math.floor(i / 2000));
    ctx.strokeStyle = colour; ctx.lineWidth = 1; ctx.beginPath();
    for (let k = 0; k <= i; k += step) {
      const [px, py] = worldToScreen(wx[k], wy[k]);
      if (k) ctx.lineTo(px, py); else ctx.moveTo(px, py);
    }
    const [px, py] = worldToScreen(wx[i], wy[i]); ctx.lineTo(px, py); ctx.stroke();
  }

  function drawBody(ctx, run, i, colours) {
    const ends = linkEnds(run, i), s = state.cam.scale;
    ctx.lineCap = "round";
    ctx.lineWidth = Math.max(3, 2 * run.scene.body_radius * s);
    for (let j = 0; j + 1 < ends.length; j++) {
      ctx.strokeStyle = colours[j % 2];
      const [ax, ay] = worldToScreen(...ends[j]), [bx, by] = worldToScreen(...ends[j + 1]);
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    }
    ctx.fillStyle = "#fff";
    for (let j = 1; j + 1 < ends.length; j++) {
      const [px, py] = worldToScreen(...ends[j]);
      ctx.beginPath(); ctx.arc(px, py, Math.max(1.5, 0.3 * run.scene.body_radius * s), 0, 2 * Math.PI); ctx.fill();
    }
    const head = worldToScreen(...ends[ends.length - 1]);
    ctx.fillStyle = colours[2];
    ctx.beginPath(); ctx.arc(head[0], head[1], Math.max(3, 0.8 * run.scene.body_radius * s), 0, 2 * Math.PI); ctx.fill();
    return head;
  }

  function drawScene() {
    const { ctx, w, h } = canvasSize(sceneCanvas);
    if (state.follow && runs[0].cols["plant.w_x"]) {
      const i = indexAt(runs[0], state.time);
      state.cam.x = runs[0].cols["plant.w_x"][i]; state.cam.y = runs[0].cols["plant.w_y"][i];
    }
    ctx.fillStyle = "#fbfaf5"; ctx.fillRect(0, 0, w, h);
    drawGround(ctx, runs[0].scene);
    state.heads = [];
    runs.forEach((run, k) => {
      const i = indexAt(run, state.time);
      drawTrail(ctx, run, i, RUN_COLOURS[k][0]);
      state.heads.push(drawBody(ctx, run, i, RUN_COLOURS[k]));
    });
    state.drawnBodies = runs.length;
    drawScaleBar(ctx, h);
    drawSlope(ctx, w, runs[0].scene.slope);
  }

  function drawScaleBar(ctx, h) {
    const metres = Math.pow(10, Math.floor(Math.log10(120 / state.cam.scale)));
    ctx.strokeStyle = "#333"; ctx.lineWidth = 2; ctx.beginPath();
    ctx.moveTo(12, h - 14); ctx.lineTo(12 + metres * state.cam.scale, h - 14); ctx.stroke();
    ctx.fillStyle = "#333"; ctx.font = "12px sans-serif"; ctx.fillText(metres + " m", 12, h - 20);
  }

  function drawSlope(ctx, w, slope) {
    if (!slope || !slope[0]) return;
    const [angle, direction] = slope, cx = w - 40, cy = 40;
    ctx.strokeStyle = "#555"; ctx.lineWidth = 2; ctx.beginPath();
    ctx.moveTo(cx, cy); ctx.lineTo(cx + 25 * Math.cos(direction), cy - 25 * Math.sin(direction)); ctx.stroke();
    ctx.fillStyle = "#555"; ctx.font = "11px sans-serif";
    ctx.fillText("downhill " + (angle * 180 / Math.PI).toFixed(1) + "\u00b0", cx - 35, cy + 40);
  }

  // ---------------------------------------------------------------- the plots
  const plots = [];
  const PAD = { left: 58, right: 10, top: 18, bottom: 20 };

  function addPlot(spec) {
    const box = document.createElement("div"); box.className = "plot";
    const canvas = document.createElement("canvas");
    const close = document.createElement("button"); close.textContent = "\u00d7"; close.className = "close";
    close.title = "remove this plot";
    box.appendChild(close); box.appendChild(canvas);
    document.getElementById("plots").appendChild(box);
    const series = [];
    spec.series.forEach((s, k) => runs.forEach((run, r) => {
      if (run.cols[s.column]) series.push({ run: r, column: s.column, label: s.label || s.column, colour: SERIES_COLOURS[k % SERIES_COLOURS.length], dash: s.reference || r > 0 });
    }));
    let lo = Infinity, hi = -Infinity;
    for (const s of series) for (const v of runs[s.run].cols[s.column]) { if (v < lo) lo = v; if (v > hi) hi = v; }
    if (!isFinite(lo)) { lo = -1; hi = 1; }
    if (hi - lo < 1e-12) { lo -= 0.5; hi += 0.5; }
    const plot = { title: spec.title, unit: spec.unit || "", series: series, canvas: canvas, lo: lo, hi: hi, box: box };
    plots.push(plot);
    close.addEventListener("click", () => { box.remove(); plots.splice(plots.indexOf(plot), 1); });
    const toTime = (e) => {
      const rect = canvas.getBoundingClientRect();
      const u = (e.clientX - rect.left - PAD.left) / (rect.width - PAD.left - PAD.right);
      return tMin + Math.min(Math.max(u, 0), 1) * (tMax - tMin);
    };
    canvas.addEventListener("click", (e) => setTime(toTime(e)));
    canvas.addEventListener("mousemove", (e) => { if (!state.playing) setTime(toTime(e)); });
    drawPlot(plot);
    return plot;
  }

  function drawPlot(plot) {          // the lines drawn once per size (a cached layer), the cursor each frame
    const { ctx, w, h } = canvasSize(plot.canvas);
    const ratio = window.devicePixelRatio || 1;
    if (!plot.layer || plot.layer.width !== plot.canvas.width || plot.layer.height !== plot.canvas.height) {
      plot.layer = document.createElement("canvas");
      plot.layer.width = plot.canvas.width; plot.layer.height = plot.canvas.height;
      const layer = plot.layer.getContext("2d");
      layer.setTransform(ratio, 0, 0, ratio, 0, 0);
      drawPlotLines(layer, plot, w, h);
    }
    ctx.setTransform(1, 0, 0, 1, 0, 0); ctx.drawImage(plot.layer, 0, 0); ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    const ph = h - PAD.top - PAD.bottom, x = plotX(plot.canvas, w)(state.time);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(x, PAD.top); ctx.lineTo(x, PAD.top + ph); ctx.stroke();
    readout(ctx, plot, w);
  }

  function plotX(canvas, w) {
    const pw = w - PAD.left - PAD.right;
    return (t) => PAD.left + (t - tMin) / (tMax - tMin || 1) * pw;
  }

  function drawPlotLines(ctx, plot, w, h) {
    const pw = w - PAD.left - PAD.right, ph = h - PAD.top - PAD.bottom;
    const X = plotX(plot.canvas, w);
    const Y = (v) => PAD.top + (plot.hi - v) / (plot.hi - plot.lo) * ph;
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
    ctx.strokeStyle = "#ccc"; ctx.lineWidth = 1; ctx.strokeRect(PAD.left, PAD.top, pw, ph);
    ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
    ctx.fillText(plot.title + (plot.unit ? " [" + plot.unit + "]" : ""), PAD.left, 12);
    ctx.fillText(plot.hi.toPrecision(3), 2, PAD.top + 8); ctx.fillText(plot.lo.toPrecision(3), 2, PAD.top + ph);
    ctx.fillText(tMin.toFixed(1) + " s", PAD.left, h - 5); ctx.fillText(tMax.toFixed(1) + " s", PAD.left + pw - 40, h - 5);
    for (const s of plot.series) drawSeries(ctx, runs[s.run], runs[s.run].cols[s.column], s, X, Y, pw);
  }

  function drawSeries(ctx, run, values, s, X, Y, pw) {
    const t = run.t, n = t.length;
    ctx.strokeStyle = s.colour; ctx.lineWidth = 1.2; ctx.setLineDash(s.dash ? [4, 3] : []);
    ctx.beginPath();
    if (n <= 2 * pw) {
      for (let i = 0; i < n; i++) { if (i) ctx.lineTo(X(t[i]), Y(values[i])); else ctx.moveTo(X(t[i]), Y(values[i])); }
    } else {                          // decimated for drawing only: the min and max of each pixel column
      let column = -1, lo = 0, hi = 0, first = true;
      for (let i = 0; i <= n; i++) {
        const c = i < n ? Math.floor(X(t[i])) : -2;
        if (c !== column && column >= 0) {
          if (first) { ctx.moveTo(column, Y(lo)); first = false; } else ctx.lineTo(column, Y(lo));
          ctx.lineTo(column, Y(hi));
        }
        if (i === n) break;
        if (c !== column) { column = c; lo = hi = values[i]; } else { if (values[i] < lo) lo = values[i]; if (values[i] > hi) hi = values[i]; }
      }
    }
    ctx.stroke(); ctx.setLineDash([]);
  }

  function readout(ctx, plot, w) {
    ctx.font = "11px monospace";
    let y = PAD.top + 12;
    const shown = plot.series.slice(0, 8);
    for (const s of shown) {
      const run = runs[s.run], v = run.cols[s.column][indexAt(run, state.time)];
      const text = (runs.length > 1 ? run.label + ": " : "") + s.label + " = " + format(v);
      const width = ctx.measureText(text).width, x = w - PAD.right - width - 4;
      ctx.fillStyle = "rgba(255, 255, 255, 0.85)"; ctx.fillRect(x - 2, y - 10, width + 4, 13);
      ctx.fillStyle = s.colour; ctx.fillText(text, x, y); y += 13;
    }
  }

  function format(v) { return Number.isFinite(v) ? v.toPrecision(DATA.digits) : String(v); }

  // ---------------------------------------------------------------- the page
  function draw() {
    drawScene();
    for (const plot of plots) drawPlot(plot);
    const i = indexAt(runs[0], state.time);
    document.getElementById("clock").textContent = "t = " + runs[0].t[i].toFixed(3) + " s";
    state.frames++;
  }

  function wire() {
    const slider = document.getElementById("slider");
    slider.max = String(runs[0].t.length - 1);
    slider.addEventListener("input", () => setTime(runs[0].t[Number(slider.value)]));
    document.getElementById("play").addEventListener("click", () => (state.playing ? pause() : play()));
    document.getElementById("back").addEventListener("click", () => stepFrame(-1));
    document.getElementById("forward").addEventListener("click", () => stepFrame(1));
    document.getElementById("speed").addEventListener("change", (e) => { state.speed = Number(e.target.value); });
    document.getElementById("follow").addEventListener("change", (e) => { state.follow = e.target.checked; draw(); });
    document.getElementById("fit").addEventListener("click", () => { fitView(); draw(); });
    document.getElementById("png").addEventListener("click", savePng);
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "INPUT" && e.target.type === "text") return;
      if (e.key === " ") { e.preventDefault(); state.playing ? pause() : play(); }
      else if (e.key === "ArrowRight") stepFrame(1);
      else if (e.key === "ArrowLeft") stepFrame(-1);
    });
    wireCamera();
    wireColumns();
    window.addEventListener("resize", draw);
  }

  function wireCamera() {
    let drag = null;
    sceneCanvas.addEventListener("wheel", (e) => {
      e.preventDefault(); state.cam.scale *= Math.exp(-e.deltaY * 0.001); draw();
    }, { passive: false });
    sceneCanvas.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
    window.addEventListener("mouseup", () => { drag = null; });
    window.addEventListener("mousemove", (e) => {
      if (!drag) return;
      state.cam.x -= (e.clientX - drag[0]) / state.cam.scale; state.cam.y += (e.clientY - drag[1]) / state.cam.scale;
      drag = [e.clientX, e.clientY]; draw();
    });
  }

  function wireColumns() {
    const list = document.getElementById("columns"), input = document.getElementById("add");
    const names = new Set();
    runs.forEach((run) => Object.keys(run.cols).forEach((name) => names.add(name)));
    [...names].sort().forEach((name) => { const o = document.createElement("option"); o.value = name; list.appendChild(o); });
    input.addEventListener("change", () => {
      const name = input.value.trim();
      if (!names.has(name)) return;
      addPlot({ title: name, unit: runs[0].units[name] || "", series: [{ column: name }] });
      input.value = ""; draw();
    });
  }

  function savePng() {
    const link = document.createElement("a");
    link.download = "snake_t" + state.time.toFixed(2) + "s.png";
    link.href = sceneCanvas.toDataURL("image/png");
    link.click();
  }

  window.snakeViewer = {
    setTime: setTime, time: () => state.time, play: play, pause: pause,
    setSpeed: (v) => { state.speed = v; document.getElementById("speed").value = String(v); },
    headScreen: (k) => state.heads[k || 0], worldToScreen: worldToScreen,
    bodies: () => state.drawnBodies, frames: () => state.frames, errors: errors,
    plots: () => plots.map((p) => p.canvas.getBoundingClientRect().toJSON()),
    plotTitles: () => plots.map((p) => p.title + (p.unit ? " [" + p.unit + "]" : "")),
    range: () => [tMin, tMax], plotPad: PAD, pegs: (k) => runs[k || 0].scene.pegs.length,
  };
  wire();
  fitView();
  DATA.plots.forEach(addPlot);
  setTime(tMin);
  window.snakeViewer.firstFrameMs = performance.now();   // since the page's navigation began
  document.body.dataset.ready = "1";
})();
