// discus-jax explore: the figures. The 3-D, top and side views of a throw, the front, the
// sensitivity bars (Plotly.js, vendored; plain DOM for the bars). No state of its own: app.js
// passes what to draw.
"use strict";
window.ExploreViews = (() => {
  const fmt = (v, d) => (v === null || v === undefined || !Number.isFinite(v) ? "–" : v.toFixed(d));

  function el(tag, attrs = {}, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (k === "text") e.textContent = v;
      else if (v !== null && v !== undefined && v !== false) e.setAttribute(k, v === true ? "" : v);
    }
    for (const c of children) e.append(c);
    return e;
  }

  function sectorLines(len, sectorDeg) {
    const h = (sectorDeg / 2) * Math.PI / 180;
    const cx = len * Math.cos(h), cy = len * Math.sin(h);
    const circ = [...Array(49).keys()].map((k) => (2 * Math.PI * k) / 48);
    return {
      x: [0, cx, null, 0, cx], y: [0, cy, null, 0, -cy],
      cx: circ.map((a) => 1.25 * Math.cos(a)), cy: circ.map((a) => 1.25 * Math.sin(a)),
    };
  }

  const LINE = "#1f6fd1", GHOST = "#8a94a3", SECTOR = "#c8452f";

  function drawViews(t, meta, g) {
    const L = meta.labels;
    const tr = t.trajectory;
    const len = Math.max(90, (t.distance_m || 0) + 10);
    const s = sectorLines(len, meta.sector_deg);
    const top = Math.max(20, Math.max(...tr.height, ...(g ? g.trajectory.height : [0])) + 3);
    const land = t.landed ? [t.x_m, t.y_m] : null;
    const zeros = (a) => a.map((v) => (v === null ? null : 0));
    const d3 = [
      { type: "scatter3d", mode: "lines", name: "flight", x: tr.x, y: tr.y, z: tr.height, line: { color: LINE, width: 5 } },
      { type: "scatter3d", mode: "lines", name: "sector", x: s.x, y: s.y, z: zeros(s.x), line: { color: SECTOR, width: 3 }, hoverinfo: "skip" },
      { type: "scatter3d", mode: "lines", name: "circle", x: s.cx, y: s.cy, z: zeros(s.cx), line: { color: "#333", width: 2 }, hoverinfo: "skip" },
    ];
    const top2 = [
      { type: "scatter", mode: "lines", name: "flight", x: tr.x, y: tr.y, line: { color: LINE, width: 2.5 } },
      { type: "scatter", mode: "lines", name: "sector", x: s.x, y: s.y, line: { color: SECTOR, width: 1.5 }, hoverinfo: "skip" },
      { type: "scatter", mode: "lines", name: "circle", x: s.cx, y: s.cy, line: { color: "#333", width: 1 }, hoverinfo: "skip" },
    ];
    const side = [{ type: "scatter", mode: "lines", name: "flight", x: tr.x, y: tr.height, line: { color: LINE, width: 2.5 } }];
    if (land) {
      d3.push({ type: "scatter3d", mode: "markers", name: "landing", x: [land[0]], y: [land[1]], z: [0], marker: { color: SECTOR, size: 4 } });
      top2.push({ type: "scatter", mode: "markers", name: "landing", x: [land[0]], y: [land[1]], marker: { color: SECTOR, symbol: "x", size: 10 } });
    }
    if (g) {
      const gt = g.trajectory;
      d3.push({ type: "scatter3d", mode: "lines", name: g.name, x: gt.x, y: gt.y, z: gt.height, line: { color: GHOST, width: 4, dash: "dash" } });
      top2.push({ type: "scatter", mode: "lines", name: g.name, x: gt.x, y: gt.y, line: { color: GHOST, width: 2, dash: "dash" } });
      side.push({ type: "scatter", mode: "lines", name: g.name, x: gt.x, y: gt.height, line: { color: GHOST, width: 2, dash: "dash" } });
    }
    const margin = { l: 55, r: 30, t: 30, b: 45 };
    const modebar = { orientation: "v" };  // beside the plot, not over its title
    const cfg = { displaylogo: false, responsive: true };
    const l3 = {
      title: { text: "3-D view", font: { size: 13 }, x: 0.02, xanchor: "left" }, margin: { l: 0, r: 0, t: 30, b: 0 }, showlegend: false, uirevision: "keep", modebar,
      scene: {
        xaxis: { title: { text: L.x }, range: [0, len] },
        // (X, Y, height) is left-handed: a reversed Y keeps the picture unmirrored (as plots.py does)
        yaxis: { title: { text: L.y }, range: [35, -35] },
        zaxis: { title: { text: L.height }, range: [0, top] },
        aspectmode: "manual", aspectratio: { x: 2.0, y: 0.8, z: 0.45 },
        camera: { eye: { x: -1.5, y: -1.5, z: 0.6 } },
      },
    };
    const lt = {
      title: { text: "top view, from above (the thrower's right is down)", font: { size: 13 }, x: 0.02, xanchor: "left" }, margin, modebar, showlegend: false, uirevision: "keep",
      xaxis: { title: { text: L.x }, range: [-2, len] },
      yaxis: { title: { text: L.y }, range: [35, -35], scaleanchor: "x" },
    };
    const ls = {
      title: { text: "side view", font: { size: 13 }, x: 0.02, xanchor: "left" }, margin, modebar, showlegend: false, uirevision: "keep",
      xaxis: { title: { text: L.x }, range: [-2, len] }, yaxis: { title: { text: L.height }, range: [0, top] },
    };
    return Promise.all([
      Plotly.react("view3d", d3, l3, cfg), Plotly.react("view_top", top2, lt, cfg), Plotly.react("view_side", side, ls, cfg),
    ]);
  }

  function bar(value, scale, kind) {
    const b = el("div", { class: `bar ${kind === "share" ? "share-bar" : ""}` });
    if (kind === "share") {
      const w = `${Math.max(0, Math.min(100, 100 * value))}%`;
      b.style.setProperty("--w", w);
      b.append(el("div", { class: "fill share", style: `width:${w}` }), el("span", { class: "val", text: `${fmt(100 * value, 1)} %` }));
      return b;
    }
    const frac = scale > 0 ? Math.min(1, Math.abs(value) / scale) * 50 : 0;
    const pos = value >= 0;
    b.append(
      el("div", { class: "zero" }),
      el("div", { class: `fill ${pos ? "gain" : "loss"}`, style: `${pos ? "left" : "right"}:50%;width:${frac}%` }),
      el("span", { class: "val", text: `${value >= 0 ? "+" : ""}${fmt(value, 2)} m` }),
    );
    return b;
  }

  function drawFront(m, sel, rb, L) {
    const traces = [{
      type: "scatter", mode: "markers", name: "front members",
      x: m.map((p) => p.distance_m), y: m.map((p) => p.f2_m),
      text: m.map((p) => `member ${p.member}${p.sweet_spot ? " (sweet spot)" : ""}`),
      hovertemplate: "%{text}<br>distance %{x:.2f} m<br>robustness F2 %{y:.2f} m<extra></extra>",
      marker: {
        size: m.map((p) => (p.member === sel ? 15 : 10)), symbol: m.map((p) => (p.sweet_spot ? "star" : "circle")),
        color: m.map((p) => (p.member === sel ? "#c8452f" : "#1f6fd1")), line: { color: "#fff", width: 1 },
      },
    }];
    if (rb && rb.distance_m !== null && rb.f2_m.value !== null) {
      traces.push({
        type: "scatter", mode: "markers", name: "shown design", x: [rb.distance_m], y: [rb.f2_m.value],
        hovertemplate: "shown design<br>distance %{x:.2f} m<br>robustness F2 %{y:.2f} m (fresh)<extra></extra>",
        marker: { symbol: "cross-thin-open", size: 16, color: "#1d2430", line: { width: 2 } },
      });
    }
    const layout = {
      margin: { l: 60, r: 10, t: 10, b: 45 }, showlegend: false, hovermode: "closest", uirevision: "keep",
      xaxis: { title: { text: L.distance } }, yaxis: { title: { text: `${L.f2} (lower is steadier)` } },
    };
    return Plotly.react("front", traces, layout, { displaylogo: false, responsive: true });
  }

  function tagFront(m, selected) {
    // one SVG mark per member, in the order of pareto.csv: give each its member number
    const layer = document.getElementById("front").querySelector(".scatterlayer");
    if (!layer) return;
    const first = layer.querySelector(".trace");
    if (!first) return;
    first.querySelectorAll("path.point").forEach((p, i) => {
      const k = m[i].member;
      p.setAttribute("data-member", String(k));
      if (k === selected) p.setAttribute("data-selected", "true"); else p.removeAttribute("data-selected");
    });
  }

  return { fmt, el, bar, drawViews, drawFront, tagFront };
})();
