// The page of `snake-cosim view SWEEP_DIR`: a sweep's summary as a sortable table and a scatter
// of any two of its numeric columns. Clicking a row or a point opens that variant's viewer page
// where its result file exists, and says why not where it does not. Self-contained: the data
// is the JSON of the script element sweep-data.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("sweep-data").textContent);
  const errors = [];
  window.addEventListener("error", (e) => errors.push(String(e.message)));
  const state = { sortColumn: -1, ascending: true, order: DATA.rows.map((_, i) => i), x: 0, y: 1 };
  const idColumn = DATA.columns.indexOf("id");

  function number(cell) { const v = Number(cell); return cell !== "" && Number.isFinite(v) ? v : null; }

  function open(id) {
    const target = DATA.pages[id];
    const message = document.getElementById("message");
    if (target) { window.location.href = target; return true; }
    message.textContent = "variant " + id + ": " + (DATA.missing[id] || "no page");
    return false;
  }

  function sortBy(column) {
    state.ascending = state.sortColumn === column ? !state.ascending : true;
    state.sortColumn = column;
    const key = (i) => DATA.rows[i][column];
    state.order.sort((a, b) => {
      const u = number(key(a)), v = number(key(b));
      const c = u !== null && v !== null ? u - v : String(key(a)).localeCompare(String(key(b)));
      return state.ascending ? c : -c;
    });
    table();
  }

  function table() {
    const head = document.getElementById("head"), body = document.getElementById("body");
    head.innerHTML = ""; body.innerHTML = "";
    const tr = document.createElement("tr");
    DATA.columns.forEach((name, c) => {
      const th = document.createElement("th");
      th.textContent = name + (state.sortColumn === c ? (state.ascending ? " \u25b2" : " \u25bc") : "");
      th.addEventListener("click", () => sortBy(c));
      tr.appendChild(th);
    });
    head.appendChild(tr);
    for (const i of state.order) {
      const row = document.createElement("tr"), id = DATA.rows[i][idColumn];
      row.className = DATA.pages[id] ? "has-page" : "no-page";
      row.dataset.id = id;
      for (const cell of DATA.rows[i]) { const td = document.createElement("td"); td.textContent = cell; row.appendChild(td); }
      row.addEventListener("click", () => open(id));
      body.appendChild(row);
    }
  }

  const canvas = document.getElementById("scatter");
  const PAD = 48;
  let points = [];

  function scatter() {
    const ctx = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
    const xs = DATA.numeric[state.x], ys = DATA.numeric[state.y];
    points = [];
    if (xs === undefined || ys === undefined) return;
    const pairs = DATA.rows.map((r) => [number(r[xs]), number(r[ys]), r[idColumn]]).filter((p) => p[0] !== null && p[1] !== null);
    if (!pairs.length) return;
    const range = (k) => { let lo = Math.min(...pairs.map((p) => p[k])), hi = Math.max(...pairs.map((p) => p[k]));
      if (hi - lo < 1e-12) { lo -= 0.5; hi += 0.5; } return [lo, hi]; };
    const [x0, x1] = range(0), [y0, y1] = range(1);
    const X = (v) => PAD + (v - x0) / (x1 - x0) * (w - 2 * PAD), Y = (v) => h - PAD - (v - y0) / (y1 - y0) * (h - 2 * PAD);
    ctx.strokeStyle = "#ccc"; ctx.strokeRect(PAD, PAD, w - 2 * PAD, h - 2 * PAD);
    ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
    ctx.fillText(DATA.columns[xs] + ": " + x0.toPrecision(3) + " .. " + x1.toPrecision(3), PAD, h - 14);
    ctx.fillText(DATA.columns[ys] + ": " + y0.toPrecision(3) + " .. " + y1.toPrecision(3), PAD, 20);
    for (const [u, v, id] of pairs) {
      const px = X(u), py = Y(v);
      ctx.fillStyle = DATA.pages[id] ? "#1f4e99" : "#bbb";
      ctx.beginPath(); ctx.arc(px, py, 4, 0, 2 * Math.PI); ctx.fill();
      points.push([px, py, id]);
    }
  }

  function axisSelects() {
    for (const [name, key] of [["x", "x"], ["y", "y"]]) {
      const select = document.getElementById(name);
      DATA.numeric.forEach((c, k) => { const o = document.createElement("option"); o.value = String(k); o.textContent = DATA.columns[c]; select.appendChild(o); });
      select.value = String(state[key]);
      select.addEventListener("change", () => { state[key] = Number(select.value); scatter(); });
    }
  }

  canvas.addEventListener("click", (e) => {
    const rect = canvas.getBoundingClientRect();
    const x = (e.clientX - rect.left) * canvas.width / rect.width, y = (e.clientY - rect.top) * canvas.height / rect.height;
    let best = null, distance = 8;
    for (const [px, py, id] of points) { const d = Math.hypot(px - x, py - y); if (d < distance) { best = id; distance = d; } }
    if (best !== null) open(best);
  });

  window.sweepViewer = {
    open: open, sortBy: sortBy, errors: errors, order: () => state.order.map((i) => DATA.rows[i][idColumn]),
    points: () => points.map(([x, y, id]) => [x * canvas.getBoundingClientRect().width / canvas.width,
      y * canvas.getBoundingClientRect().height / canvas.height, id]),
  };
  [state.x, state.y] = DATA.axes;
  axisSelects(); table(); scatter();
  document.body.dataset.ready = "1";
})();
