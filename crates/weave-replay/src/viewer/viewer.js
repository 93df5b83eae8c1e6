"use strict";
// The weave replay viewer. Decodes the replay inlined in this page (layout: crates/weave-replay
// src/format.rs) and draws it on two canvases to scale: the whole road and a detail window.
// Exposes `window.weaveReplay` (seek, toCanvas, pixel, ...) for scripted checks.
(function () {
  const FLAG = { CAV: 1, SCRIPTED: 2, OFF_RAMP: 4, LEFT: 8, RIGHT: 16, MISSED: 32, ON_RAMP: 64 };
  const COLOUR = {
    hvMain: "#8c96a0", hvOff: "#e39b2d", cavMain: "#2f6fdb", cavOff: "#14a44d", scripted: "#f2f2f2",
    road: "#3c4047", zone: "#4b515a", ground: "#dfe6d6", marking: "#f2f2f2", barrier: "#b9c4ad",
    cell: "#6b727c", miss: "#ff2a1f", signal: "#ffc400", window: "#ffd54f", text: "#1d2126",
  };
  // Heat map: blue (low) - pale yellow - red (high), opaque so that a cell shows its value alone.
  const HEAT = [[44, 123, 182], [255, 255, 191], [215, 25, 28]];
  const PAD = 8; // horizontal padding of both views [px]

  const status = document.getElementById("status");
  const el = (id) => document.getElementById(id);

  function b64ToBytes(s) {
    const bin = atob(s);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }

  async function gunzip(bytes) {
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }

  function vehicleColour(flags) {
    if (flags & FLAG.SCRIPTED) return COLOUR.scripted;
    const off = (flags & FLAG.OFF_RAMP) !== 0;
    if (flags & FLAG.CAV) return off ? COLOUR.cavOff : COLOUR.cavMain;
    return off ? COLOUR.hvOff : COLOUR.hvMain;
  }

  function heatColour(u) {
    const v = Math.min(1, Math.max(0, u)) * (HEAT.length - 1);
    const i = Math.min(HEAT.length - 2, Math.floor(v));
    const f = v - i;
    const c = HEAT[i].map((a, j) => Math.round(a + f * (HEAT[i + 1][j] - a)));
    return `rgb(${c[0]},${c[1]},${c[2]})`;
  }

  class Frames {
    constructor(header, data) {
      this.h = header;
      this.data = data;
      this.dv = new DataView(data.buffer, data.byteOffset, data.byteLength);
      const f = header.frames;
      this.n = f.time_s.length;
      this.cells = header.road.lanes * header.road.cells_per_lane;
      this.components = header.cell_value_names.length;
      this.offsets = new Array(this.n + 1);
      let at = 0;
      for (let k = 0; k < this.n; k++) {
        this.offsets[k] = at;
        at += 13 * f.vehicles[k] + (f.has_cell_values[k] ? 4 * this.cells * this.components : 0);
      }
      this.offsets[this.n] = at;
      if (at !== data.length) throw new Error(`replay data: the index describes ${at} bytes, the block holds ${data.length}`);
      this.cache = new Map();
    }

    // Decoded frame k: columns of the vehicles, a map id -> row, and the cell values.
    get(k) {
      const hit = this.cache.get(k);
      if (hit) return hit;
      const h = this.h, dv = this.dv, o = this.offsets[k], n = h.frames.vehicles[k];
      const fr = {
        n, id: new Uint32Array(n), x: new Float64Array(n), y: new Float64Array(n), heading: new Float64Array(n),
        speed: new Float64Array(n), flags: new Uint8Array(n), row: new Map(), cells: null,
      };
      for (let i = 0; i < n; i++) {
        fr.id[i] = dv.getUint32(o + 4 * i, true);
        fr.x[i] = h.road.x_start_m + h.x_quantum_m * dv.getUint16(o + 4 * n + 2 * i, true);
        fr.y[i] = h.y_quantum_m * dv.getInt16(o + 6 * n + 2 * i, true);
        fr.heading[i] = 1e-4 * dv.getInt16(o + 8 * n + 2 * i, true);
        fr.speed[i] = 0.01 * dv.getUint16(o + 10 * n + 2 * i, true);
        fr.flags[i] = this.data[o + 12 * n + i];
        fr.row.set(fr.id[i], i);
      }
      if (h.frames.has_cell_values[k]) {
        const m = this.cells * this.components;
        fr.cells = new Float32Array(m);
        for (let j = 0; j < m; j++) fr.cells[j] = dv.getFloat32(o + 13 * n + 4 * j, true);
      }
      if (this.cache.size > 16) this.cache.delete(this.cache.keys().next().value);
      this.cache.set(k, fr);
      return fr;
    }

    // Index of the last frame at or before time t (0 before the first).
    at(t) {
      const ts = this.h.frames.time_s;
      let lo = 0, hi = this.n - 1;
      if (t <= ts[0]) return 0;
      if (t >= ts[hi]) return hi;
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (ts[mid] <= t) lo = mid; else hi = mid;
      }
      return lo;
    }

    // Range [min, max] of every cell-value component over the run.
    ranges() {
      const r = [];
      for (let j = 0; j < this.components; j++) r.push([Infinity, -Infinity]);
      for (let k = 0; k < this.n; k++) {
        if (!this.h.frames.has_cell_values[k]) continue;
        const c = this.get(k).cells;
        for (let i = 0; i < c.length; i++) {
          const j = i % this.components;
          if (Number.isFinite(c[i])) {
            r[j][0] = Math.min(r[j][0], c[i]);
            r[j][1] = Math.max(r[j][1], c[i]);
          }
        }
      }
      return r;
    }
  }

  // A view maps road coordinates (x along the road, y from the right edge of lane 0) to pixels.
  class View {
    constructor(canvas, top, bottom) {
      this.canvas = canvas;
      this.ctx = canvas.getContext("2d");
      this.top = top;
      this.bottom = bottom;
    }

    layout(x0, x1, roadWidth) {
      const dpr = window.devicePixelRatio || 1;
      const cssWidth = Math.max(200, this.canvas.clientWidth || 1200);
      const w = Math.round(cssWidth * dpr);
      this.x0 = x0;
      this.x1 = x1;
      this.scale = (w - 2 * PAD * dpr) / (x1 - x0);
      this.dpr = dpr;
      this.roadPx = roadWidth * this.scale;
      const h = Math.round(this.top * dpr + this.roadPx + this.bottom * dpr);
      if (this.canvas.width !== w) this.canvas.width = w;
      if (this.canvas.height !== h) this.canvas.height = h;
      this.canvas.style.height = `${h / dpr}px`;
    }

    px(x) { return PAD * this.dpr + (x - this.x0) * this.scale; }
    py(y) { return this.top * this.dpr + this.roadPx - y * this.scale; }
    toRoadX(clientX) {
      const r = this.canvas.getBoundingClientRect();
      return this.x0 + ((clientX - r.left) * this.dpr - PAD * this.dpr) / this.scale;
    }
  }

  class Viewer {
    constructor(header, frames) {
      this.h = header;
      this.road = header.road;
      this.frames = frames;
      this.t = header.frames.time_s[0];
      this.tEnd = header.frames.time_s[frames.n - 1];
      this.playing = false;
      this.rate = 1;
      this.span = 200;
      this.focusX = 0.5 * this.road.weaving_end_m;
      this.heat = "";
      this.ranges = frames.ranges();
      this.overview = new View(el("overview"), 26, 14);
      this.detail = new View(el("detail"), 22, 22);
      this.setupControls();
      this.legend();
    }

    setupControls() {
      const scrub = el("scrub");
      scrub.min = String(this.t);
      scrub.max = String(this.tEnd);
      scrub.step = String(this.h.frame_interval_s);
      scrub.addEventListener("input", () => this.seek(Number(scrub.value)));
      el("play").addEventListener("click", () => (this.playing ? this.pause() : this.play()));
      el("rate").addEventListener("change", (e) => { this.rate = Number(e.target.value); });
      el("span").addEventListener("change", (e) => { this.span = Number(e.target.value); this.render(); });
      el("window").textContent = this.h.live_window_s.toFixed(0);
      const heat = el("heat");
      if (this.h.cell_value_names.length === 0) {
        el("heat-label").title = "this run's controller has no upper level (no cell weights)";
        heat.disabled = true;
      } else {
        this.h.cell_value_names.forEach((name) => {
          const o = document.createElement("option");
          o.value = name;
          o.textContent = name;
          heat.appendChild(o);
        });
        this.heat = this.h.cell_value_names[0];
        heat.value = this.heat;
      }
      heat.addEventListener("change", (e) => { this.heat = e.target.value; this.legend(); this.render(); });
      const ov = this.overview.canvas;
      let dragging = false;
      const move = (e) => { this.focusX = this.overview.toRoadX(e.clientX); this.render(); };
      ov.addEventListener("pointerdown", (e) => { dragging = true; move(e); });
      window.addEventListener("pointermove", (e) => { if (dragging) move(e); });
      window.addEventListener("pointerup", () => { dragging = false; });
      window.addEventListener("resize", () => this.render());
      window.addEventListener("keydown", (e) => {
        if (e.target && e.target.tagName === "SELECT") return;
        if (e.key === " ") { e.preventDefault(); this.playing ? this.pause() : this.play(); }
        if (e.key === "ArrowRight") this.seek(this.t + this.h.frame_interval_s);
        if (e.key === "ArrowLeft") this.seek(this.t - this.h.frame_interval_s);
      });
    }

    legend() {
      const items = [
        [COLOUR.hvMain, "HV to mainline"], [COLOUR.hvOff, "HV to off-ramp"],
        [COLOUR.cavMain, "CAV to mainline"], [COLOUR.cavOff, "CAV to off-ramp"],
      ];
      const parts = items.map(([c, t]) => `<span><i style="background:${c}"></i>${t}</span>`);
      parts.push(`<span><i style="background:${COLOUR.signal}"></i>turn signal</span>`);
      parts.push(`<span><i style="background:transparent;border:2px solid ${COLOUR.miss}"></i>missed its exit</span>`);
      const j = this.h.cell_value_names.indexOf(this.heat);
      if (j >= 0) {
        const [lo, hi] = this.ranges[j];
        const grad = `linear-gradient(90deg, ${heatColour(0)}, ${heatColour(0.5)}, ${heatColour(1)})`;
        parts.push(`<span>${this.heat}: ${fmt(lo)} <i class="ramp" style="background:${grad}"></i> ${fmt(hi)}</span>`);
      }
      el("legend").innerHTML = parts.join("");
    }

    play() {
      if (this.t >= this.tEnd) this.t = this.h.frames.time_s[0];
      this.playing = true;
      el("play").textContent = "Pause";
      let last = performance.now();
      const tick = (now) => {
        if (!this.playing) return;
        this.t = Math.min(this.tEnd, this.t + ((now - last) / 1000) * this.rate);
        last = now;
        this.render();
        if (this.t >= this.tEnd) this.pause();
        else requestAnimationFrame(tick);
      };
      requestAnimationFrame(tick);
    }

    pause() {
      this.playing = false;
      el("play").textContent = "Play";
    }

    seek(t) {
      this.t = Math.min(this.tEnd, Math.max(this.h.frames.time_s[0], t));
      this.render();
    }

    // Vehicles at time t, interpolated between the two frames around it (by id).
    vehiclesAt(t) {
      const F = this.frames, ts = this.h.frames.time_s;
      const k = F.at(t);
      const a = F.get(k);
      const out = [];
      let b = null, u = 0;
      if (k + 1 < F.n && t > ts[k]) {
        b = F.get(k + 1);
        u = (t - ts[k]) / (ts[k + 1] - ts[k]);
      }
      for (let i = 0; i < a.n; i++) {
        let x = a.x[i], y = a.y[i], hd = a.heading[i], sp = a.speed[i];
        const j = b ? b.row.get(a.id[i]) : undefined;
        if (j !== undefined) {
          x += u * (b.x[j] - x);
          y += u * (b.y[j] - y);
          hd += u * (b.heading[j] - hd);
          sp += u * (b.speed[j] - sp);
        }
        out.push({ id: a.id[i], x, y, heading: hd, speed: sp, flags: a.flags[i] });
      }
      return { k, vehicles: out, cells: a.cells };
    }

    render() {
      const r = this.road;
      const width = r.lanes * r.lane_width_m;
      this.overview.layout(r.x_start_m, r.x_end_m, width);
      const half = 0.5 * this.span;
      const fx = Math.min(r.x_end_m - half, Math.max(r.x_start_m + half, this.focusX));
      this.focusX = fx;
      this.detail.layout(fx - half, fx + half, width);
      const state = this.vehiclesAt(this.t);
      for (const view of [this.overview, this.detail]) this.draw(view, state, view === this.overview);
      const f = this.h.frames;
      el("time").textContent = this.t.toFixed(1);
      el("speed").textContent = f.speed_kmh[state.k].toFixed(1);
      el("flow").textContent = f.exit_flow_veh_per_lane_h[state.k].toFixed(0);
      const correct = f.correct_exit_flow_veh_per_lane_h || [];
      el("correct").textContent = correct.length > state.k ? correct[state.k].toFixed(0) : "–";
      el("misses").textContent = String(f.misses[state.k]);
      el("count").textContent = String(state.vehicles.length);
      const scrub = el("scrub");
      if (document.activeElement !== scrub) scrub.value = String(this.t);
    }

    draw(view, state, isOverview) {
      const ctx = view.ctx, r = this.road, s = view.scale, dpr = view.dpr;
      const W = r.lane_width_m;
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.fillStyle = COLOUR.ground;
      ctx.fillRect(0, 0, view.canvas.width, view.canvas.height);
      const X = (x) => view.px(x), Y = (y) => view.py(y);
      const xs = Math.max(view.x0, r.x_start_m), xe = Math.min(view.x1, r.x_end_m);
      ctx.fillStyle = COLOUR.road;
      ctx.fillRect(X(xs), Y(r.lanes * W), X(xe) - X(xs), r.lanes * W * s);
      ctx.fillStyle = COLOUR.zone;
      ctx.fillRect(X(0), Y(r.lanes * W), X(r.weaving_end_m) - X(0), r.lanes * W * s);
      // Heat map of the selected cell-value component.
      const j = this.h.cell_value_names.indexOf(this.heat);
      if (j >= 0 && state.cells) {
        const [lo, hi] = this.ranges[j];
        const n = this.h.cell_value_names.length, per = r.cells_per_lane, len = r.weaving_end_m / per;
        for (let lane = 0; lane < r.lanes; lane++) {
          for (let c = 0; c < per; c++) {
            const v = state.cells[(lane * per + c) * n + j];
            if (!Number.isFinite(v)) continue;
            ctx.fillStyle = heatColour(hi > lo ? (v - lo) / (hi - lo) : 0.5);
            ctx.fillRect(X(c * len), Y((lane + 1) * W), len * s, W * s);
          }
        }
      }
      // Cell borders.
      ctx.strokeStyle = COLOUR.cell;
      ctx.lineWidth = Math.max(1, 0.6 * dpr);
      for (let c = 1; c < r.cells_per_lane; c++) {
        const x = X((c * r.weaving_end_m) / r.cells_per_lane);
        ctx.beginPath();
        ctx.moveTo(x, Y(r.lanes * W));
        ctx.lineTo(x, Y(0));
        ctx.stroke();
      }
      // Lane markings: dashed between lanes, solid at the edges and at the ramp separations.
      const line = (x0, x1, y, dash, colour, widthPx) => {
        if (x1 <= x0) return;
        ctx.strokeStyle = colour;
        ctx.lineWidth = widthPx;
        ctx.setLineDash(dash);
        ctx.beginPath();
        ctx.moveTo(X(x0), Y(y));
        ctx.lineTo(X(x1), Y(y));
        ctx.stroke();
        ctx.setLineDash([]);
      };
      const thin = Math.max(1, 0.15 * s), dash = [3 * s, 9 * s];
      line(xs, xe, 0, [], COLOUR.marking, thin);
      line(xs, xe, r.lanes * W, [], COLOUR.marking, thin);
      for (let lane = 1; lane < r.lanes; lane++) {
        if (lane === 1 && r.auxiliary) {
          line(xs, Math.min(xe, 0), W, [], COLOUR.barrier, Math.max(2, 0.5 * s));
          line(Math.max(xs, 0), Math.min(xe, r.weaving_end_m), W, dash, COLOUR.marking, thin);
          line(Math.max(xs, r.weaving_end_m), xe, W, [], COLOUR.barrier, Math.max(2, 0.5 * s));
        } else {
          line(xs, xe, lane * W, dash, COLOUR.marking, thin);
        }
      }
      // Vehicles: rectangles about the centre of gravity, turned by the heading.
      const L = r.vehicle_length_m, B = r.vehicle_width_m;
      const blink = Math.floor(this.t * 3) % 2 === 0;
      for (const v of state.vehicles) {
        if (v.x < view.x0 - L || v.x > view.x1 + L) continue;
        ctx.setTransform(1, 0, 0, 1, X(v.x), Y(v.y));
        ctx.rotate(-v.heading);
        ctx.fillStyle = vehicleColour(v.flags);
        ctx.fillRect(-0.5 * L * s, -0.5 * B * s, L * s, B * s);
        if (v.flags & FLAG.MISSED) {
          ctx.strokeStyle = COLOUR.miss;
          ctx.lineWidth = Math.max(1.5, 0.35 * s);
          ctx.strokeRect(-0.5 * L * s, -0.5 * B * s, L * s, B * s);
        }
        if (blink && (v.flags & (FLAG.LEFT | FLAG.RIGHT))) {
          // Left is +y on the road, up on the screen (local -y before the flip).
          const side = v.flags & FLAG.LEFT ? -0.5 * B * s : 0.5 * B * s - Math.max(1, 0.5 * s);
          const q = Math.max(1, 0.5 * s);
          ctx.fillStyle = COLOUR.signal;
          ctx.fillRect(0.5 * L * s - q, side, q, q);
          ctx.fillRect(-0.5 * L * s, side, q, q);
        }
      }
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      // Labels and, on the overview, the detail window.
      ctx.fillStyle = COLOUR.text;
      ctx.font = `${11 * dpr}px system-ui, sans-serif`;
      ctx.textBaseline = "bottom";
      const labelY = Y(r.lanes * W) - 4 * dpr;
      if (isOverview) {
        if (r.auxiliary) {
          ctx.fillText("on-ramp (lane 0)", X(r.x_start_m) + 2 * dpr, labelY);
          ctx.fillText("off-ramp (lane 0)", X(r.weaving_end_m) + 4 * dpr, labelY);
        }
        ctx.fillText(`weaving zone, ${r.weaving_end_m.toFixed(0)} m, ${r.cells_per_lane} cells per lane`, X(0) + 4 * dpr, labelY);
        ctx.strokeStyle = COLOUR.window;
        ctx.lineWidth = 2 * dpr;
        const d = this.detail;
        ctx.strokeRect(X(d.x0), Y(r.lanes * W) - 2 * dpr, (d.x1 - d.x0) * s, r.lanes * W * s + 4 * dpr);
      } else {
        ctx.textBaseline = "top";
        const step = this.span <= 100 ? 10 : this.span <= 200 ? 25 : 50;
        for (let x = Math.ceil(view.x0 / step) * step; x <= view.x1; x += step) {
          ctx.fillRect(X(x), Y(0), Math.max(1, dpr), 4 * dpr);
          ctx.fillText(`${x} m`, X(x) + 2 * dpr, Y(0) + 5 * dpr);
        }
        ctx.textBaseline = "bottom";
        ctx.fillText(`detail ${view.x0.toFixed(0)} to ${view.x1.toFixed(0)} m`, X(view.x0) + 2 * dpr, labelY);
      }
    }
  }

  function fmt(v) {
    if (!Number.isFinite(v)) return "–";
    return Math.abs(v) >= 100 ? v.toFixed(0) : v.toPrecision(3);
  }

  async function main() {
    const file = JSON.parse(el("weave-replay-data").textContent);
    const h = file.header;
    if (h.format !== "weave-replay/1") throw new Error(`unknown replay format ${h.format}`);
    if (h.frames.time_s.length === 0) throw new Error("the replay has no frames");
    const data = await gunzip(b64ToBytes(file.data));
    const frames = new Frames(h, data);
    const viewer = new Viewer(h, frames);
    viewer.render();
    const views = { overview: viewer.overview, detail: viewer.detail };
    window.weaveReplay = {
      header: h,
      frameCount: frames.n,
      frameTime: (k) => h.frames.time_s[k],
      time: () => viewer.t,
      playing: () => viewer.playing,
      seek: (t) => viewer.seek(t),
      focus: (x, span) => { if (span) viewer.span = span; viewer.focusX = x; viewer.render(); },
      setHeat: (name) => { viewer.heat = name; viewer.legend(); viewer.render(); },
      frame: (k) => { const f = frames.get(k); return { id: Array.from(f.id), x: Array.from(f.x), y: Array.from(f.y), flags: Array.from(f.flags) }; },
      // Canvas pixel (device pixels) of road point (x, y) in a view ("overview" or "detail").
      toCanvas: (name, x, y) => ({ x: views[name].px(x), y: views[name].py(y) }),
      pixel: (name, px, py) => Array.from(views[name].ctx.getImageData(Math.floor(px), Math.floor(py), 1, 1).data),
      colours: COLOUR,
      heatColour,
    };
    document.body.dataset.ready = "1";
  }

  main().catch((e) => {
    status.textContent = `cannot show this replay: ${e.message}`;
    document.body.dataset.ready = "error";
    console.error(e);
  });
})();
