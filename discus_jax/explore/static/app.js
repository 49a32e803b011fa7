// discus-jax explore: the page. Inputs -> JSON API (server.py) -> numbers, Plotly views, bars.
//
// Each kind of answer (throw, robustness, sensitivity) has one request in flight at most;
// inputs that arrive meanwhile are sent as one request when it returns (the latest values),
// so the page follows a dragged slider without a queue. The F2 figures are asked for once
// the throw has answered, so that the two do not share the cores. Timings (input -> figures drawn)
// are kept in window.explore.stats for the tests.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  const state = {
    meta: null, design: {}, cond: {}, fixed: new Set(), seq: 0, t: {},
    rendered: { throw: 0, robust: 0, sens: 0 }, ghost: null, selected: null, lastThrow: null, lastRobust: null,
  };
  const stats = { throw: [], robust: [], sens: [], server: { throw: [], robust: [], sens: [] }, errors: [] };
  window.explore = { state, stats };

  const { fmt, el, bar } = window.ExploreViews;
  const num = (v, digits) => (Number.isFinite(v) ? v.toFixed(digits) : "");

  async function api(path, body) {
    const opt = body === undefined ? {} : {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
    };
    const r = await fetch(path, opt);
    let data;
    try { data = await r.json(); } catch (e) { data = { error: `${r.status} ${r.statusText}` }; }
    return { ok: r.ok, status: r.status, data };
  }

  function setStatus(text, busy) {
    $("status").textContent = text;
    $("status").classList.toggle("busy", !!busy);
  }

  // ------------------------------------------------------------------ inputs

  function stepOf(v) {
    const step = Math.pow(10, Math.floor(Math.log10((v.ga_high - v.ga_low) / 300)));
    return { step, digits: Math.max(0, -Math.round(Math.log10(step))) };
  }

  function buildInputs(meta) {
    const tb = $("variables").tBodies[0];
    for (const v of meta.variables) {
      const { step, digits } = stepOf(v);
      v.digits = digits;
      const slider = el("input", {
        type: "range", id: `${v.name}_slider`, min: v.ga_low, max: v.ga_high, step, "aria-label": `${v.label} slider`,
      });
      const box = el("input", { type: "number", id: v.name, step: "any", "aria-describedby": "input_error" });
      const keep = el("input", { type: "checkbox", id: `${v.name}_fixed`, "aria-label": `keep the ${v.label} when refining` });
      slider.addEventListener("input", () => {
        box.value = num(+slider.value, digits);
        setValue("design", v.name, +slider.value);
      });
      box.addEventListener("input", () => {
        if (box.value.trim() === "" || !Number.isFinite(+box.value)) return;
        slider.value = Math.min(v.ga_high, Math.max(v.ga_low, +box.value));
        setValue("design", v.name, +box.value);
      });
      keep.addEventListener("change", () => (keep.checked ? state.fixed.add(v.name) : state.fixed.delete(v.name)));
      const lab = el("label", { for: v.name, title: `${v.description}; optimizer range ${v.ga_low} to ${v.ga_high} ${v.unit}`, text: v.label });
      tb.append(el("tr", {}, el("td", {}, lab), el("td", {}, slider), el("td", {}, box), el("td", {}, keep)));
    }
    const cb = $("conditions").tBodies[0];
    for (const c of meta.conditions) {
      const box = el("input", { type: "number", id: c.id, step: c.step, "aria-describedby": "input_error" });
      box.addEventListener("input", () => {
        if (box.value.trim() === "" || !Number.isFinite(+box.value)) return;
        setValue("cond", c.id, +box.value);
      });
      cb.append(el("tr", {}, el("td", {}, el("label", { for: c.id, text: c.label })), el("td", {}, box)));
    }
  }

  function showDesign(design, cond) {
    for (const v of state.meta.variables) {
      state.design[v.name] = design[v.name];
      $(v.name).value = num(design[v.name], v.digits);
      $(`${v.name}_slider`).value = Math.min(v.ga_high, Math.max(v.ga_low, design[v.name]));
    }
    if (cond) for (const [k, val] of Object.entries(cond)) { state.cond[k] = val; $(k).value = val; }
    changed();
  }

  function setValue(group, name, value) {
    (group === "design" ? state.design : state.cond)[name] = value;
    changed();
  }

  function body() {
    const c = state.cond;
    return {
      design: { ...state.design },
      conditions: {
        speed: c.speed, rho: c.rho, release: [c.release_x, c.release_y, c.release_z], wind: [c.wind_x, c.wind_y, c.wind_z],
      },
      fixed: [...state.fixed],
    };
  }

  function changed() {
    state.seq += 1;
    state.t[state.seq] = performance.now();
    for (const id of ["expected_legal", "f2", "foul_fraction"]) $(id).classList.add("stale");
    $("sensitivity").classList.add("stale");
    request("throw");  // then the F2 figures (renderThrow): on two cores the throw goes first
    clearTimeout(state.sensTimer);
    // once the design rests: it takes seconds, on the cores the sliders use (hold: for timing them alone)
    state.sensTimer = setTimeout(() => !window.explore.holdSensitivity && request("sens"), 1500);
  }

  // ------------------------------------------------------------------ requests, one in flight per kind

  const URL = { throw: "/api/throw", robust: "/api/robustness", sens: "/api/sensitivity" };
  const chan = { throw: {}, robust: {}, sens: {} };
  window.explore.chan = chan;

  function request(kind) {
    const c = chan[kind];
    if (c.busy) { c.again = true; return; }
    send(kind);
  }

  async function send(kind) {
    const c = chan[kind];
    c.busy = true; c.again = false;
    const seq = state.seq;
    if (kind === "sens") $("sensitivity_note").textContent = "computing… (the gradient through the flight takes seconds)";
    try {
      const r = await api(URL[kind], body());
      if (seq >= state.rendered[kind]) await RENDER[kind](r, seq);
    } catch (e) {
      setStatus(`the server does not answer (${e.message || e})`);
    } finally {
      c.busy = false;
      if (c.again) send(kind);
    }
  }

  function done(kind, seq, ok, serverMs) {
    state.rendered[kind] = seq;
    if (ok) { stats[kind].push(performance.now() - state.t[seq]); stats.server[kind].push(serverMs); }
    document.body.dataset[`${kind}Seq`] = String(seq);
  }

  function inputError(data) {
    const box = $("input_error");
    document.querySelectorAll("[aria-invalid=true]").forEach((e) => e.removeAttribute("aria-invalid"));
    if (!data) { box.hidden = true; box.textContent = ""; return; }
    box.hidden = false;
    box.textContent = data.error;
    if (data.field && $(data.field)) $(data.field).setAttribute("aria-invalid", "true");
  }

  // ------------------------------------------------------------------ the throw and its views

  async function renderThrow(r, seq) {
    if (!r.ok) {
      inputError(r.data);
      $("distance").classList.add("stale");
      done("throw", seq, false);
      done("robust", seq, false);  // the same input error: no F2 figures for it
      return;
    }
    inputError(null);
    const t = r.data;
    state.lastThrow = t;
    $("distance").classList.remove("stale");
    $("distance").textContent = fmt(t.distance_m, 2);
    $("in_sector").textContent = !t.landed ? "" : t.in_sector ? "inside the sector" : "outside the sector: a foul";
    $("in_sector").className = t.landed && !t.in_sector ? "small worse" : "small";
    $("flight_time").textContent = fmt(t.flight_time_s, 2);
    $("max_height").textContent = fmt(t.max_height_m, 2);
    $("release_aoa").textContent = fmt(t.release_aoa_deg, 1);
    $("land_x").textContent = fmt(t.landed ? t.x_m : null, 2);
    $("land_y").textContent = fmt(t.landed ? t.y_m : null, 2);
    $("throw_message").hidden = !t.message;
    $("throw_message").textContent = t.message || "";
    // the views first, then the F2 figures: on two cores the server's F2 work would share them
    await window.ExploreViews.drawViews(t, state.meta, state.ghost);
    done("throw", seq, true, t.server_ms);
    request("robust");
  }

  // ------------------------------------------------------------------ robustness

  async function renderRobust(r, seq) {
    const ids = ["expected_legal", "f2", "foul_fraction"];
    if (!r.ok) {
      for (const id of ids) $(id).classList.add("stale");
      $("robust_note").textContent = r.status === 422 ? "" : r.data.error;
      done("robust", seq, false);
      return;
    }
    const d = r.data;
    state.lastRobust = d;
    for (const id of ids) $(id).classList.remove("stale");
    $("f2").textContent = fmt(d.f2_m.value, 2);
    $("f2_se").textContent = fmt(d.f2_m.se, 2);
    $("foul_fraction").textContent = fmt(100 * d.foul_fraction.value, 1);
    $("foul_fraction_se").textContent = fmt(100 * d.foul_fraction.se, 1);
    $("mean_distance").textContent = `${fmt(d.mean_distance_m.value, 2)} ± ${fmt(d.mean_distance_m.se, 2)}`;
    $("expected_legal").textContent = d.expected_legal_m ? fmt(d.expected_legal_m.value, 2) : "–";
    $("expected_legal_se").textContent = d.expected_legal_m ? fmt(d.expected_legal_m.se, 2) : "–";
    $("robust_note").textContent = (d.message ? d.message + ". " : "") +
      `F2, expected legal distance and foul fraction: ${d.n.toLocaleString("en")} fresh perturbed throws ` +
      `(each variable off by up to its Table 1 MC range, uniform), new throws for every design; seed ${d.seed} ` +
      `(discus-jax robustness --seed ${d.seed} repeats them); ± one standard error.`;
    if (state.meta.run) drawFront();
    done("robust", seq, true, d.server_ms);
  }

  // ------------------------------------------------------------------ sensitivity

  async function renderSens(r, seq) {
    const note = $("sensitivity_note");
    if (!r.ok) {
      note.textContent = r.status === 422 ? "(not computed: an input is out of range)" : r.data.error;
      done("sens", seq, false);
      return;
    }
    const d = r.data;
    const stale = seq !== state.seq;
    $("sensitivity").classList.toggle("stale", stale);
    note.textContent = `at distance ${fmt(d.distance_m, 2)} m: spread (SD) of distance ${fmt(d.sd_sampled_m, 2)} m sampled ` +
      `(${d.samples_total.toLocaleString("en")} throws), ${fmt(d.sd_linear_m, 2)} m to first order; seed ${d.seed}` +
      (stale ? " — for an earlier design, updating…" : "");
    const scale = Math.max(1e-9, ...d.rows.flatMap((x) => [Math.abs(x.change_minus_m || 0), Math.abs(x.change_plus_m || 0)]));
    const thead = $("sensitivity").tHead;
    thead.replaceChildren(el("tr", {},
      el("th", { text: "variable" }), el("th", { text: "error (Table 1 MC range)" }),
      el("th", { text: "distance change, variable low by the error [m]" }),
      el("th", { text: "distance change, variable high by the error [m]" }),
      el("th", { text: "share of the spread of distance (first order)" }),
    ));
    const tb = $("sensitivity").tBodies[0];
    tb.replaceChildren(...d.rows.map((x) => el("tr", { "data-variable": x.name },
      el("td", { text: x.label }), el("td", { text: `± ${x.half_width} ${x.unit_text}` }),
      el("td", {}, bar(x.change_minus_m, scale, "change")), el("td", {}, bar(x.change_plus_m, scale, "change")),
      el("td", {}, bar(x.share_linear, 1, "share")),
    )));
    done("sens", seq, !stale, d.server_ms);
  }

  const RENDER = { throw: renderThrow, robust: renderRobust, sens: renderSens };

  // ------------------------------------------------------------------ the run's front

  // the members with both numbers (all, for a run of discus-jax optimize), in the order of pareto.csv
  const plotted = () => state.meta.run.members.filter((p) => p.distance_m !== null && p.f2_m !== null);
  const drawFront = () => window.ExploreViews.drawFront(plotted(), state.selected, state.lastRobust, state.meta.labels);
  const tagFront = () => window.ExploreViews.tagFront(plotted(), state.selected);

  function selectMember(k) {
    const m = state.meta.run.members[k];
    if (!m) return;
    state.selected = k;
    state.ghost = null;
    $("front_note").textContent = `— member ${k}${m.sweet_spot ? " (the sweet spot)" : ""} shown`;
    showDesign(m.design);
    drawFront();
  }

  // ------------------------------------------------------------------ refine

  async function refine() {
    const btn = $("refine");
    const status = $("refine_status");
    btn.disabled = true;
    btn.setAttribute("aria-busy", "true");
    setStatus("refining…", true);
    status.textContent = "starting…";
    const start = { design: { ...state.design }, throw: state.lastThrow };
    try {
      const r = await api("/api/refine", body());
      if (!r.ok) { status.textContent = r.data.error; return; }
      const id = r.data.job;
      for (;;) {
        await new Promise((res) => setTimeout(res, 500));
        const s = await api(`/api/refine/${id}`);
        if (!s.ok) { status.textContent = s.data.error; return; }
        const j = s.data;
        const p = j.progress || {};
        const el_s = `${j.elapsed_s.toFixed(0)} s`;
        if (j.state === "running") {
          status.textContent = p.phase === "compiling" ? `compiling the gradient through the flight (the first step; about a minute on two cores)… ${el_s}`
            : p.phase === "step" ? `step ${p.step} of ${p.steps}: distance ${fmt(p.distance_m, 2)} m (refinement step)… ${el_s}`
            : p.phase === "evaluating" ? `flying the start and the end on ${state.meta.n_robust.toLocaleString("en")} fresh throws… ${el_s}`
            : `starting… ${el_s}`;
          continue;
        }
        if (j.state === "failed") { status.textContent = j.error; if (j.field && $(j.field)) $(j.field).setAttribute("aria-invalid", "true"); return; }
        status.textContent = `done in ${j.elapsed_s.toFixed(0)} s`;
        showRefined(j.result, start);
        return;
      }
    } catch (e) {
      status.textContent = `the server does not answer (${e.message || e})`;
    } finally {
      btn.disabled = false;
      btn.removeAttribute("aria-busy");
      setStatus("ready");
    }
  }

  function showRefined(res, start) {
    const b = res.before, a = res.after;
    const row = (label, vb, va, d, higherBetter, se) => {
      const diff = va - vb;
      const cls = !Number.isFinite(diff) || Math.abs(diff) < 1e-9 ? "" : (diff > 0) === higherBetter ? "better" : "worse";
      return el("tr", {}, el("td", { text: label }), el("td", { text: fmt(vb, d) + (se ? ` ± ${fmt(se[0], d)}` : "") }),
        el("td", { text: fmt(va, d) + (se ? ` ± ${fmt(se[1], d)}` : "") }),
        el("td", { class: cls, text: `${diff >= 0 ? "+" : ""}${fmt(diff, d)}` }));
    };
    const rb = b.robustness, ra = a.robustness;
    const el_b = rb.expected_legal_m, el_a = ra.expected_legal_m;
    const t1 = el("table", { id: "refine_table" },
      el("tr", {}, el("th", { text: "" }), el("th", { text: "before" }), el("th", { text: "after" }), el("th", { text: "change" })),
      row("distance [m]", b.throw.distance_m, a.throw.distance_m, 2, true),
      row("expected legal distance [m]", el_b && el_b.value, el_a && el_a.value, 2, true, el_b && el_a ? [el_b.se, el_a.se] : null),
      row("robustness F2 [m]", rb.f2_m.value, ra.f2_m.value, 2, false, [rb.f2_m.se, ra.f2_m.se]),
      row("foul fraction [%]", 100 * rb.foul_fraction.value, 100 * ra.foul_fraction.value, 1, false,
        [100 * rb.foul_fraction.se, 100 * ra.foul_fraction.se]),
    );
    const varsByName = Object.fromEntries(state.meta.variables.map((v) => [v.name, v]));
    const t2 = el("table", { id: "refine_changed" },
      el("tr", {}, el("th", { text: "variable changed" }), el("th", { text: "before" }), el("th", { text: "after" }), el("th", { text: "change" })),
      ...res.changed.map((c) => {
        const dg = varsByName[c.name].digits + 1;
        return el("tr", {}, el("td", { text: c.label }), el("td", { text: fmt(c.before, dg) }), el("td", { text: fmt(c.after, dg) }),
          el("td", { text: `${c.after >= c.before ? "+" : ""}${fmt(c.after - c.before, dg)}` }));
      }),
    );
    const note = el("p", { class: "small", text:
      `Before and after on the same ${rb.n.toLocaleString("en")} fresh perturbed throws (seed ${rb.seed}); ` +
      `${res.steps} steps for the ${res.objective} on ${res.mc_samples} perturbed throws` +
      (res.fixed.length ? `, keeping ${res.fixed.join(", ")}` : "") + `. The dashed line in the views is the throw before.` });
    const back = el("button", { type: "button", id: "show_before", text: "show the design before" });
    back.addEventListener("click", () => { state.ghost = null; showDesign(start.design); });
    $("refine_result").replaceChildren(t1, t2, note, back);
    state.ghost = { name: "before", trajectory: b.throw.trajectory };
    showDesign(a.design);
  }

  // ------------------------------------------------------------------ start

  async function main() {
    const r = await api("/api/meta");
    const meta = r.data;
    state.meta = meta;
    buildInputs(meta);
    $("refine_about").textContent = `Gradient steps (${meta.refine.steps}, Adam) through the flight for the expected legal ` +
      `distance on ${meta.refine.mc_samples} perturbed throws, inside the optimizer's ranges; tick "keep" for the ` +
      `variables to leave as they are. Then the start and the end fly ${meta.n_robust.toLocaleString("en")} fresh throws.`;
    $("refine").addEventListener("click", refine);
    $("reset_table2").addEventListener("click", () => { state.selected = null; state.ghost = null; if (meta.run) drawFront(); showDesign(meta.defaults.design); });
    let start = meta.defaults.design;
    if (meta.run) {
      const run = meta.run;
      $("run_panel").hidden = false;
      $("run_info").textContent = `run ${run.path} (${run.members.length} front members)`;
      $("run_notes").textContent = run.notes.join(" ");
      $("reset_run").hidden = run.sweet_index === null;
      $("reset_run").addEventListener("click", () => selectMember(run.sweet_index));
      await drawFront();
      $("front").on("plotly_afterplot", tagFront);
      tagFront();
      $("front").on("plotly_click", (ev) => {
        const p = ev.points && ev.points[0];
        if (p && p.curveNumber === 0) selectMember(plotted()[p.pointIndex].member);
      });
      if (meta.defaults.run_design) { start = meta.defaults.run_design; state.selected = run.sweet_index; }
    }
    for (const [k, v] of Object.entries(meta.defaults.conditions)) { state.cond[k] = v; $(k).value = v; }
    setStatus("ready");
    showDesign(start);
    if (meta.run && state.selected !== null) drawFront();
  }

  window.addEventListener("error", (e) => stats.errors.push(String(e.message)));
  main().catch((e) => setStatus(`could not start: ${e.message || e}`));
})();
