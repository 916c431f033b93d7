/* drystone playground: the page.  Every verdict, force, colour and failure point comes from the server
 * (docs/playground.md); this file only draws the scene the server sent (SVG, side lengths, y up) and
 * computes lattice geometry for the previews of a placement (which cells a block would cover).
 * Vanilla JavaScript, no framework, nothing fetched from elsewhere. */
(function () {
  "use strict";

  var S3 = Math.sqrt(3) / 2;
  var SVGNS = "http://www.w3.org/2000/svg";
  var PT = 100 / 72; // pixels per point, as the pictures (dpi 100)

  function $(id) { return document.getElementById(id); }

  var st = {
    info: null, context: null, palette: [], style: null, setups: [],
    history: [], cursor: 0, kind: "setup", meta: {},
    shape: 0, robot: 0, variant: 0, hover: null, hotMask: -1,
    mask: null, job: null, playTimer: null, busy: false, clickAt: null,
    occupied: null, exposed: []
  };

  // ------------------------------------------------------------------ the server

  function api(method, path, body) {
    var opt = { method: method, headers: {} };
    if (body !== undefined) {
      opt.headers["Content-Type"] = "application/json";
      opt.body = JSON.stringify(body);
    }
    return fetch(path, opt).then(function (r) {
      return r.json().catch(function () { return { error: "the server answered " + r.status + " without JSON" }; })
        .then(function (data) {
          if (!r.ok) {
            var err = new Error(data.error || ("HTTP " + r.status));
            err.status = r.status;
            throw err;
          }
          return data;
        });
    });
  }

  function status(text, isError) {
    var el = $("status");
    el.textContent = text || "";
    el.classList.toggle("error", !!isError);
  }

  function busy(on) {
    st.busy = on;
    $("status").setAttribute("data-busy", on ? "1" : "0");
  }

  function fail(err) {
    busy(false);
    status(err.message || String(err), true);
  }

  // ------------------------------------------------------------------ lattice geometry (drawing only)

  function xy(x, y) { return [x + y / 2, y * S3]; }

  function cellVerts(c) {
    var x = c[0], y = c[1];
    return c[2] === 0 ? [xy(x, y), xy(x + 1, y), xy(x, y + 1)] : [xy(x, y), xy(x + 1, y), xy(x + 1, y - 1)];
  }

  // the side (x, y, r, s) seen from the triangle on its other side (drystone.sim.lattice.side_neighbour)
  function neighbour(sd) {
    var x = sd[0], y = sd[1], r = sd[2], s = sd[3], flip = 1 - 2 * r;
    return [x + (s === 2 ? -flip : 0), y + (s === 0 ? 0 : flip), 1 - r, s];
  }

  var SIDE_ENDS = [[[0, 0], [1, 0]], [[1, 0], [0, 1]], [[0, 1], [0, 0]],
                   [[0, 0], [1, 0]], [[0, 0], [1, -1]], [[1, 0], [1, -1]]];

  function sideEnds(sd) {
    var e = SIDE_ENDS[3 * sd[2] + sd[3]];
    var a = xy(sd[0] + e[0][0], sd[1] + e[0][1]), b = xy(sd[0] + e[1][0], sd[1] + e[1][1]);
    return [a[0], a[1], b[0], b[1]];
  }

  function key(c) { return c[0] + "," + c[1] + "," + c[2]; }

  // outer sides of a set of cells, as segments [ax, ay, bx, by]
  function outline(cells) {
    var own = {};
    cells.forEach(function (c) { own[key(c)] = true; });
    var out = [];
    cells.forEach(function (c) {
      for (var s = 0; s < 3; s++) {
        var sd = [c[0], c[1], c[2], s];
        if (!own[key(neighbour(sd))]) { out.push(sideEnds(sd)); }
      }
    });
    return out;
  }

  // the cell under a point (world coordinates)
  function cellAt(px, py) {
    var v = py / S3, y = Math.floor(v), u = px - v / 2, x = Math.floor(u);
    return (u - x) + (v - y) < 1 ? [x, y, 0] : [x, y + 1, 1];
  }

  function inGrid(c) {
    var g = frame().scene.grid;
    return c[0] >= 0 && c[1] >= 0 && c[0] < g[0] && c[1] < g[1];
  }

  function fits(cells) {
    return cells.every(function (c) { return inGrid(c) && !st.occupied[key(c)]; });
  }

  function shifted(cells, dx, dy) { return cells.map(function (c) { return [c[0] + dx, c[1] + dy, c[2]]; }); }

  function segDist(px, py, e) {
    var ax = e[0], ay = e[1], dx = e[2] - ax, dy = e[3] - ay;
    var t = Math.max(0, Math.min(1, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)));
    return Math.hypot(px - ax - t * dx, py - ay - t * dy);
  }

  // ------------------------------------------------------------------ SVG

  function el(name, attrs, parent) {
    var e = document.createElementNS(SVGNS, name);
    for (var k in attrs) { if (attrs[k] !== undefined && attrs[k] !== null) { e.setAttribute(k, attrs[k]); } }
    if (parent) { parent.appendChild(e); }
    return e;
  }

  function clear(id) { var g = $(id); while (g.firstChild) { g.removeChild(g.firstChild); } return g; }

  function n(v) { return Math.round(v * 10000) / 10000; }

  function trisPath(flat) {
    var d = [];
    for (var i = 0; i + 5 < flat.length; i += 6) {
      d.push("M" + n(flat[i]) + " " + n(-flat[i + 1]) + "L" + n(flat[i + 2]) + " " + n(-flat[i + 3]) +
             "L" + n(flat[i + 4]) + " " + n(-flat[i + 5]) + "Z");
    }
    return d.join("");
  }

  function segPath(segs) {
    return segs.map(function (e) { return "M" + n(e[0]) + " " + n(-e[1]) + "L" + n(e[2]) + " " + n(-e[3]); }).join("");
  }

  function flatSegs(flat) {
    var out = [];
    for (var i = 0; i + 3 < flat.length; i += 4) { out.push([flat[i], flat[i + 1], flat[i + 2], flat[i + 3]]); }
    return out;
  }

  function cellsTris(cells) {
    var flat = [];
    cells.forEach(function (c) { cellVerts(c).forEach(function (p) { flat.push(p[0], p[1]); }); });
    return flat;
  }

  function viewBox() {
    var sc = frame().scene;
    return $("crop").checked ? sc.crop_box : sc.grid_box;
  }

  function pxPerSide() {
    var b = viewBox(), svg = $("stage");
    var w = svg.clientWidth || 900, h = svg.clientHeight || 500;
    return Math.min(w / (b[1] - b[0]), h / (b[3] - b[2]));
  }

  // an arrow as a polygon (matplotlib quiver's shape: head 3.2 shaft widths wide, 3.6 long)
  function arrowPoints(t, v, w) {
    var L = Math.hypot(v[0], v[1]);
    if (L < Math.max(0.05, w)) { return null; }
    var ux = v[0] / L, uy = v[1] / L, nx = -uy, ny = ux;
    var hl = 3.6 * w, ha = 3.2 * w, hw = 1.6 * w;
    if (hl > L) { var f = L / hl; hl *= f; ha *= f; hw *= f; }
    function p(a, b) { return n(t[0] + ux * a + nx * b) + "," + n(-(t[1] + uy * a + ny * b)); }
    return [p(0, w / 2), p(L - ha, w / 2), p(L - hl, hw), p(L, 0), p(L - hl, -hw), p(L - ha, -w / 2), p(0, -w / 2)].join(" ");
  }

  function drawArrow(g, t, v, w, colour, edge, edgePt, haloPt) {
    var pts = arrowPoints(t, v, w);
    if (!pts) { return; }
    var sty = st.style;
    if (haloPt > 0) {
      el("polygon", { points: pts, fill: sty.halo, stroke: sty.halo, "stroke-width": (edgePt + 2 * haloPt) * PT,
                      "vector-effect": "non-scaling-stroke", "stroke-linejoin": "round" }, g);
    }
    el("polygon", { points: pts, fill: colour, stroke: edge || "none", "stroke-width": edgePt * PT,
                    "vector-effect": "non-scaling-stroke", "stroke-linejoin": "round" }, g);
  }

  function drawGrid() {
    var g = clear("layer-grid");
    if (!$("show-grid").checked) { return; }
    var grid = frame().scene.grid, cells = [];
    if (grid[0] * grid[1] > 40000) { return; } // a huge grid: its lines would only hide the blocks
    for (var x = 0; x < grid[0]; x++) { for (var y = 0; y < grid[1]; y++) { cells.push([x, y, 0], [x, y, 1]); } }
    el("path", { d: trisPath(cellsTris(cells)), fill: "none", stroke: st.style.grid, "stroke-width": 0.6 * PT,
                 "vector-effect": "non-scaling-stroke" }, g);
  }

  function draw() {
    var f = frame(), sc = f.scene, sty = st.style, svg = $("stage");
    var b = viewBox();
    svg.setAttribute("viewBox", [n(b[0]), n(-b[3]), n(b[1] - b[0]), n(b[3] - b[2])].join(" "));
    drawGrid();
    var ge = clear("layer-elements"), go = clear("layer-outlines"), gd = clear("layer-dots");
    var ga = clear("layer-arrows"), gf = clear("layer-failures"), gi = clear("layer-intents");
    var segs = [];
    sc.elements.forEach(function (e) {
      var fill = e.ground ? sty.ground : e.fill;
      var p = el("path", { d: trisPath(e.tris), fill: fill, stroke: fill, "stroke-width": 0.4 * PT,
                           "vector-effect": "non-scaling-stroke", "data-element": e.id }, ge);
      var t = el("title", {}, p);
      t.textContent = e.ground ? "ground " + e.id : ("block " + e.block + " (" + e.shape + "): load " + e.force +
        (e.held_by >= 0 ? ", held by robot " + e.held_by : ""));
      segs = segs.concat(flatSegs(e.ends));
    });
    el("path", { d: segPath(segs), fill: "none", stroke: sty.outline, "stroke-width": sty.outline_width * PT,
                 "vector-effect": "non-scaling-stroke" }, go);
    // intended placements: the failed attempt of this frame, and the block of the next state's action
    var intents = sc.intents.map(function (i) { return { robot: i.robot, segs: flatSegs(i.ends) }; });
    var next = st.history[st.cursor + 1];
    if (next && next.frame.action && next.frame.action.place) {
      intents.push({ robot: next.frame.action.robot, segs: outline(next.frame.action.place.cells) });
    }
    intents.forEach(function (i) {
      var d = segPath(i.segs);
      el("path", { d: d, fill: "none", stroke: sty.edge, "stroke-width": (sty.intent_width + 1.6) * PT,
                   "stroke-linecap": "round", "vector-effect": "non-scaling-stroke" }, gi);
      el("path", { d: d, fill: "none", stroke: i.robot >= 0 ? robotColour(i.robot) : sty.failure,
                   "stroke-width": sty.intent_width * PT, "stroke-linecap": "round",
                   "vector-effect": "non-scaling-stroke" }, gi);
    });
    sc.elements.forEach(function (e) {
      if (e.ground || e.held_by < 0) { return; }
      var c = e.centroid;
      el("circle", { cx: c[0], cy: -c[1], r: sty.dot_radius, fill: sty.halo, stroke: sty.halo,
                     "stroke-width": (1.2 + 2 * sty.halo_width) * PT, "vector-effect": "non-scaling-stroke" }, gd);
      el("circle", { cx: c[0], cy: -c[1], r: sty.dot_radius, fill: robotColour(e.held_by), stroke: sty.edge,
                     "stroke-width": 1.2 * PT, "vector-effect": "non-scaling-stroke", "data-robot": e.held_by }, gd);
    });
    if ($("show-forces").checked) {
      var w = Math.max(sty.arrow_width, Math.min(sty.arrow_points * PT / pxPerSide(), 0.25));
      sc.arrows.forEach(function (a) {
        drawArrow(ga, a.tail, a.vec, a.robot ? 1.8 * w : w, a.colour, sty.edge, a.robot ? 1.2 : 0.6, sty.halo_width);
      });
    }
    sc.failures.forEach(function (m) {
      m.arrows.forEach(function (a) { drawArrow(gf, [a[0], a[1]], [a[2], a[3]], sty.failure_width, sty.failure, null, 0, 0); });
      if (m.ring) {
        el("circle", { cx: m.point[0], cy: -m.point[1], r: 0.5, fill: "none", stroke: sty.failure,
                       "stroke-width": 4 * PT, "vector-effect": "non-scaling-stroke" }, gf);
      }
    });
    drawMask();
    drawGhost();
  }

  function robotColour(r) { var c = st.style.robots; return c[r % c.length]; }

  // ------------------------------------------------------------------ panels

  function frame() { return st.history[st.cursor].frame; }

  function verdictLine(v) {
    if (v.collision || v.out_of_bounds) {
      return "invalid placement (" + [v.collision ? "collision" : "", v.out_of_bounds ? "out of bounds" : ""]
        .filter(Boolean).join(" and ") + "); stability not checked";
    }
    if (v.error) { return v.error; }
    return (v.stable ? "stable" : "UNSTABLE") + ", " + (v.connected ? "connected" : "not connected");
  }

  function f3(v) { return (Math.round(v * 1000) / 1000).toFixed(3); }

  function panels() {
    var f = frame(), v = f.verdict, vel = $("verdict");
    vel.textContent = verdictLine(v);
    vel.className = v.stable === null ? "invalid" : (v.stable ? "stable" : "unstable");
    vel.setAttribute("data-stable", String(v.stable));
    vel.setAttribute("data-connected", String(v.connected));
    var rl = $("robot-forces");
    rl.textContent = "";
    v.robots.forEach(function (r) {
      var li = document.createElement("li");
      li.textContent = "robot " + r.robot + " holds block " + r.block + (r.force === null ? "" :
        ": force (" + f3(r.force[0]) + ", " + f3(r.force[1]) + "), torque " + f3(r.torque));
      rl.appendChild(li);
    });
    var fl = $("failure-list");
    fl.textContent = "";
    v.failure_points.forEach(function (p) {
      var li = document.createElement("li");
      li.textContent = "failure: block " + p.block + " " + p.kind + " at (" + f3(p.point[0]) + ", " + f3(p.point[1]) +
        "), " + f3(p.amount);
      fl.appendChild(li);
    });
    var cap = f.caption;
    if (f.outcome === "failure" && f.message && cap.indexOf(f.message) < 0) { cap += " — failure: " + f.message; }
    $("caption").textContent = cap;
    $("caption").setAttribute("data-outcome", f.outcome);
    var cb = f.scene.colorbar;
    $("colorbar-label").textContent = cb.label;
    $("tick-top").textContent = cb.top_tick;
    $("colorbar-bar").style.background = "linear-gradient(to top, " + st.style.cmap.join(", ") + ")";
    var last = st.history.length - 1;
    $("slider").max = String(last);
    $("slider").value = String(st.cursor);
    $("counter").textContent = "state " + st.cursor + " / " + last;
    $("undo").disabled = st.cursor === 0;
    $("first").disabled = st.cursor === 0;
    $("redo").disabled = st.cursor === last;
    $("last").disabled = st.cursor === last;
    $("play").disabled = st.cursor === last && st.playTimer === null;
    var ended = f.outcome !== "ok";
    ["release", "stay", "finish"].forEach(function (id) { $(id).disabled = ended || st.job !== null; });
    robotsPanel();
  }

  function robotsPanel() {
    var holds = frame().scene.holds, box = $("robots");
    if (box.childElementCount !== holds.length) {
      box.textContent = "";
      holds.forEach(function (_, r) {
        var lab = document.createElement("label");
        var inp = document.createElement("input");
        inp.type = "radio"; inp.name = "robot"; inp.value = String(r); inp.hidden = true;
        inp.addEventListener("change", function () { st.robot = r; robotsPanel(); hoverInfo(); drawGhost(); });
        var sw = document.createElement("span");
        sw.className = "swatch";
        sw.style.background = robotColour(r);
        lab.appendChild(inp); lab.appendChild(sw); lab.appendChild(document.createTextNode("robot " + r));
        lab.setAttribute("data-robot", String(r));
        box.appendChild(lab);
      });
    }
    if (st.robot >= holds.length) { st.robot = 0; }
    Array.prototype.forEach.call(box.children, function (lab, r) {
      lab.classList.toggle("selected", r === st.robot);
      lab.firstChild.checked = r === st.robot;
      lab.title = holds[r] >= 0 ? "holds block " + holds[r] : "holds nothing";
    });
  }

  function paletteIcon(sh) {
    var svg = el("svg", {});
    var tris = cellsTris(sh.cells), xs = [], ys = [];
    for (var i = 0; i < tris.length; i += 2) { xs.push(tris[i]); ys.push(tris[i + 1]); }
    var x0 = Math.min.apply(null, xs), x1 = Math.max.apply(null, xs), y0 = Math.min.apply(null, ys), y1 = Math.max.apply(null, ys);
    var pad = 0.15;
    svg.setAttribute("viewBox", [x0 - pad, -y1 - pad, x1 - x0 + 2 * pad, y1 - y0 + 2 * pad].join(" "));
    el("path", { d: trisPath(tris), fill: st.style.cmap[1], stroke: st.style.cmap[1], "stroke-width": 0.5,
                 "vector-effect": "non-scaling-stroke" }, svg);
    el("path", { d: segPath(outline(sh.cells)), fill: "none", stroke: st.style.outline, "stroke-width": 1,
                 "vector-effect": "non-scaling-stroke" }, svg);
    return svg;
  }

  function paletteButtons() {
    var box = $("palette");
    box.textContent = "";
    st.palette.forEach(function (sh, i) {
      var b = document.createElement("button");
      b.type = "button";
      b.setAttribute("data-shape", sh.name);
      b.title = sh.name + " (key " + (i + 1) + ")";
      b.appendChild(paletteIcon(sh));
      b.appendChild(document.createTextNode(sh.name));
      b.addEventListener("click", function () { selectShape(i); });
      box.appendChild(b);
    });
    selectShape(Math.min(st.shape, st.palette.length - 1));
  }

  function selectShape(i) {
    st.shape = i;
    st.variant = 0;
    Array.prototype.forEach.call($("palette").children, function (b, k) { b.classList.toggle("selected", k === i); });
    updateHover(st.lastPoint);
  }

  // ------------------------------------------------------------------ history

  function show(i) {
    st.cursor = Math.max(0, Math.min(st.history.length - 1, i));
    prepare();
    panels();
    draw();
    if (st.lastPoint) { updateHover(st.lastPoint); } // the pointer has not moved: show what a click there places now
    if ($("show-mask").checked) { refreshMask(); }
  }

  function prepare() {
    var sc = frame().scene, occ = {}, exposed = [];
    sc.elements.forEach(function (e) { e.cells.forEach(function (c) { occ[key(c)] = e.id; }); });
    st.occupied = occ;
    sc.elements.forEach(function (e) {
      e.sides.forEach(function (sd, i) {
        var nb = neighbour(sd);
        if (!inGrid(nb) || occ[key(nb)] !== undefined) { return; }
        exposed.push({ element: e.id, side: sd, o: sd[4], j: sd[5], ends: e.ends.slice(4 * i, 4 * i + 4) });
      });
    });
    st.exposed = exposed;
    st.hover = null;
  }

  function push(frames) {
    st.history = st.history.slice(0, st.cursor + 1).concat(frames.map(function (f) { return { frame: f }; }));
    st.mask = null;
  }

  function session(data) {
    stop();
    st.context = data.context;
    st.palette = data.palette;
    st.style = data.style;
    st.kind = data.kind;
    st.meta = data.meta || {};
    st.history = data.frames.map(function (f) { return { frame: f }; });
    st.cursor = 0;
    st.mask = null;
    st.robot = data.frames[0].next_robot >= 0 ? data.frames[0].next_robot : 0;
    if (data.path) { $("path").value = data.path; }
    if (st.context.setup) {
      $("setup").value = st.context.setup;
      if (st.context.gap !== null) { $("gap").value = String(st.context.gap); }
    }
    paletteButtons();
    show(0);
    var what = data.kind === "episode" ? "episode: " + data.frames.length + " states, " + data.outcome +
      (data.message ? " (" + data.message + ")" : "") + "; step through it with the buttons" :
      (data.kind === "structure" ? "structure" : "setup " + st.context.setup + ", gap " + st.context.gap);
    status((data.path ? data.path + ": " : "") + what);
  }

  function actions() {
    var out = [];
    for (var i = 1; i <= st.cursor; i++) { out.push(st.history[i].frame.action); }
    return out;
  }

  function stop() {
    if (st.playTimer !== null) { clearInterval(st.playTimer); st.playTimer = null; }
    $("play").textContent = "play";
  }

  function play() {
    if (st.playTimer !== null) { stop(); panels(); return; }
    if (st.cursor >= st.history.length - 1) { return; }
    $("play").textContent = "pause";
    st.playTimer = setInterval(function () {
      if (st.cursor >= st.history.length - 1) { stop(); panels(); return; }
      show(st.cursor + 1);
    }, 500);
  }

  // ------------------------------------------------------------------ building

  function candidates() {
    var h = st.hover;
    if (!h || !st.palette.length) { return []; }
    var sh = st.palette[st.shape], out = [];
    if (h.kind === "side") {
      var k = (h.o + 3) % 6, target = neighbour(h.side), mine = sh.sides[k];
      mine.forEach(function (ms, i) {
        var cells = shifted(sh.cells, target[0] - ms[0], target[1] - ms[1]);
        out.push({ kind: "side", new_side: i, k: k, cells: cells, fits: fits(cells) });
      });
    } else {
      sh.cells.forEach(function (c, i) {
        if (c[2] !== h.cell[2]) { return; }
        var cells = shifted(sh.cells, h.cell[0] - c[0], h.cell[1] - c[1]);
        out.push({ kind: "cell", anchor: i, cells: cells, fits: fits(cells) });
      });
    }
    return out;
  }

  function chosen() {
    var c = candidates();
    if (!c.length) { return null; }
    return c[((st.variant % c.length) + c.length) % c.length];
  }

  function worldPoint(ev) {
    var svg = $("stage"), pt = svg.createSVGPoint();
    pt.x = ev.clientX; pt.y = ev.clientY;
    var p = pt.matrixTransform(svg.getScreenCTM().inverse());
    return [p.x, -p.y];
  }

  function updateHover(p) {
    if (!p || !st.history.length) { return; }
    st.lastPoint = p;
    var best = null, bd = 0.2; // nearer a side than this: against it; else the cell (its centre is 0.29 from its sides)
    st.exposed.forEach(function (s) {
      var d = segDist(p[0], p[1], s.ends);
      if (d < bd) { bd = d; best = s; }
    });
    var prev = st.hover;
    if (best) {
      st.hover = { kind: "side", element: best.element, side: best.side, o: best.o, j: best.j, ends: best.ends };
    } else {
      var c = cellAt(p[0], p[1]);
      st.hover = inGrid(c) && st.occupied[key(c)] === undefined ? { kind: "cell", cell: c } : null;
    }
    if (!sameHover(prev, st.hover)) { st.variant = 0; }
    drawGhost();
    hoverInfo();
  }

  function sameHover(a, b) {
    if (!a || !b || a.kind !== b.kind) { return false; }
    return a.kind === "side" ? a.element === b.element && key(a.side) === key(b.side) && a.side[3] === b.side[3]
      : key(a.cell) === key(b.cell);
  }

  function drawGhost() {
    var g = clear("layer-ghost");
    var c = chosen(), sty = st.style;
    if (!c || frame().outcome !== "ok") { return; }
    var colour = c.fits ? robotColour(st.robot) : sty.failure;
    el("path", { d: trisPath(cellsTris(c.cells)), fill: colour, "fill-opacity": 0.25, stroke: "none" }, g);
    el("path", { d: segPath(outline(c.cells)), fill: "none", stroke: colour, "stroke-width": 2.5 * PT,
                 "stroke-dasharray": c.fits ? "none" : "4 3", "vector-effect": "non-scaling-stroke" }, g);
    if (st.hover && st.hover.kind === "side") {
      var e = st.hover.ends;
      el("path", { d: segPath([e]), stroke: sty.edge, "stroke-width": 4 * PT, "stroke-linecap": "round",
                   "vector-effect": "non-scaling-stroke" }, g);
    }
  }

  function hoverInfo() {
    var c = chosen(), h = st.hover, info = $("hover-info");
    info.removeAttribute("data-new-side");
    if (!c) { info.textContent = ""; return; }
    var all = candidates(), i = ((st.variant % all.length) + all.length) % all.length, sh = st.palette[st.shape].name;
    var where = h.kind === "side" ? (h.element < groundCount() ? "ground " + h.element : "block " + (h.element - groundCount())) +
      ", side " + h.j + " of orientation " + h.o + " (k = " + c.k + ", new side " + c.new_side + ")"
      : "free cell (" + h.cell.join(", ") + ")";
    info.textContent = sh + " against " + where + " — fit " + (i + 1) + " of " + all.length +
      (c.fits ? "" : " (does not fit)") + "; robot " + st.robot + ($("hold").checked ? " holds it" : " lets go");
    if (c.kind === "side") { info.setAttribute("data-new-side", String(c.new_side)); }
    info.setAttribute("data-kind", c.kind);
  }

  function groundCount() {
    return frame().scene.elements.filter(function (e) { return e.ground; }).length;
  }

  function placeAction() {
    var c = chosen();
    if (!c) { return null; }
    var sh = st.palette[st.shape].name, hold = $("hold").checked, place;
    if (c.kind === "side") {
      place = { shape: sh, support: st.hover.element, support_side: st.hover.j, new_side: c.new_side, k: c.k };
    } else {
      place = { shape: sh, cells: c.cells };
    }
    return { robot: st.robot, place: place, hold: hold };
  }

  function act(action) {
    if (st.busy || !action) { return; }
    var f = frame();
    if (f.outcome !== "ok") {
      status(f.outcome === "success" ? "the episode ended in success; undo to go on building" :
             "the episode ended in a failure; undo to go on building", true);
      return;
    }
    stop();
    busy(true);
    status("…");
    var t0 = st.clickAt || performance.now();
    st.clickAt = null;
    api("POST", "/api/act", { structure: f.structure, action: action, step: f.index + 1, status: f.outcome })
      .then(function (data) {
        var nf = data.frame;
        push([nf]);
        if ($("auto-robot").checked && nf.next_robot >= 0) { st.robot = nf.next_robot; }
        show(st.cursor + 1);
        busy(false);
        requestAnimationFrame(function () {
          var ms = Math.round(performance.now() - t0);
          $("status").setAttribute("data-latency", String(ms));
          status(nf.event + (nf.message ? ": " + nf.message : "") + " (" + ms + " ms)", nf.outcome === "failure");
        });
      })
      .catch(fail);
  }

  // ------------------------------------------------------------------ the mask

  function refreshMask() {
    var f = frame();
    if (!f.scene.holds.length) { $("mask-info").textContent = "no robots: no actions"; return; }
    var token = st.cursor + ":" + st.robot;
    api("POST", "/api/mask", { structure: f.structure, context: st.context, status: f.outcome, robot: st.robot })
      .then(function (m) {
        if (token !== st.cursor + ":" + st.robot) { return; }
        st.mask = m;
        $("mask-info").textContent = "robot " + m.robot + ": " + m.legal + " of " + m.n + " actions legal (" +
          m.mode + " support" + (m.remove_colliding ? ", colliding ones removed" : "") + "; " + m.note + ")" +
          (m.truncated ? "; the first " + m.actions.length + " are listed" : "");
        $("mask-info").setAttribute("data-legal", String(m.legal));
        var ol = $("mask-list");
        ol.textContent = "";
        m.actions.slice(0, 400).forEach(function (a, i) {
          var li = document.createElement("li");
          li.textContent = "#" + a.index + " " + a.shape + " on " + elementName(a.support) + " k=" + a.k +
            " j=" + a.support_side + " i=" + a.new_side + (a.fits ? "" : " (collides)");
          li.classList.toggle("blocked", !a.fits);
          li.addEventListener("mouseenter", function () { st.hotMask = i; drawMask(); });
          li.addEventListener("mouseleave", function () { st.hotMask = -1; drawMask(); });
          li.addEventListener("click", function () {
            act({ robot: a.robot, place: { shape: a.shape, support: a.support, support_side: a.support_side,
                                           new_side: a.new_side, k: a.k }, hold: true });
          });
          ol.appendChild(li);
        });
        drawMask();
      })
      .catch(fail);
  }

  function elementName(id) {
    var g = groundCount();
    return id < g ? "ground " + id : "block " + (id - g);
  }

  function drawMask() {
    var g = clear("layer-mask");
    var m = st.mask;
    if (!$("show-mask").checked || !m) { return; }
    var ok = [], bad = [];
    m.actions.forEach(function (a) { (a.fits ? ok : bad).push.apply(a.fits ? ok : bad, outline(a.cells)); });
    var colour = robotColour(m.robot);
    el("path", { d: segPath(ok), fill: "none", stroke: colour, "stroke-width": 1 * PT, "stroke-opacity": 0.7,
                 "vector-effect": "non-scaling-stroke" }, g);
    el("path", { d: segPath(bad), fill: "none", stroke: st.style.failure, "stroke-width": 0.8 * PT,
                 "stroke-dasharray": "3 3", "stroke-opacity": 0.6, "vector-effect": "non-scaling-stroke" }, g);
    var hot = m.actions[st.hotMask];
    if (hot) {
      el("path", { d: trisPath(cellsTris(hot.cells)), fill: colour, "fill-opacity": 0.5, stroke: st.style.edge,
                   "stroke-width": 1.5 * PT, "vector-effect": "non-scaling-stroke" }, g);
    }
  }

  // ------------------------------------------------------------------ finish this bridge

  function finish() {
    var f = frame();
    if (st.job || st.busy) { return; }
    stop();
    var budget = parseFloat($("budget").value) || 10;
    $("plan-status").textContent = "starting the planner…";
    api("POST", "/api/plan", { structure: f.structure, context: st.context, status: f.outcome, step: f.index + 1,
                               budget: budget, robot: st.robot })
      .then(function (job) {
        st.job = job.job;
        $("cancel").disabled = false;
        panels();
        poll(job.job, st.cursor);
      })
      .catch(function (err) { $("plan-status").textContent = err.message; });
  }

  function poll(id, from) {
    api("GET", "/api/plan/" + id).then(function (j) {
      if (st.job !== id) { return; }
      if (j.status === "running") {
        $("plan-status").textContent = "planning… " + j.elapsed.toFixed(1) + " s of " + j.budget + " s";
        setTimeout(function () { poll(id, from); }, 300);
        return;
      }
      st.job = null;
      $("cancel").disabled = true;
      $("plan-status").setAttribute("data-status", j.status);
      if (j.status === "done" && j.found) {
        $("plan-status").textContent = j.message + " (" + j.nodes + " nodes, " + j.lp_solves + " LP solves)";
        st.cursor = Math.min(from, st.history.length - 1);
        push(j.frames);
        show(st.cursor);
        play();
      } else {
        $("plan-status").textContent = j.status === "done" ? j.message : (j.status + (j.error ? ": " + j.error : ""));
        panels();
      }
    }).catch(function (err) { st.job = null; $("cancel").disabled = true; $("plan-status").textContent = err.message; panels(); });
  }

  function cancel() {
    if (!st.job) { return; }
    var id = st.job;
    st.job = null;
    api("POST", "/api/plan/" + id + "/cancel", {}).then(function (j) {
      $("plan-status").textContent = "plan " + j.status;
      $("plan-status").setAttribute("data-status", j.status);
    }).catch(function (err) { $("plan-status").textContent = err.message; });
    $("cancel").disabled = true;
    panels();
  }

  // ------------------------------------------------------------------ files

  function structureDoc() { return frame().structure; }

  function episodeDoc() {
    var base = st.history[0].frame.structure;
    if (base.blocks && base.blocks.length) {
      throw new Error("an episode starts from grounds alone, and this one started from a structure with blocks: " +
                      "save it as a structure");
    }
    var meta = { source: "drystone playground" };
    if (st.context.setup) { meta.setup = st.context.setup; meta.mode = st.context.mode; }
    if (st.context.gap !== null && st.context.gap !== undefined) { meta.gap = st.context.gap; }
    if (st.meta && st.meta.title) { meta.title = st.meta.title; }
    return { format: "drystone.episode/1",
             setup: { grid: base.grid, physics: base.physics, grounds: base.grounds },
             actions: actions(), meta: meta };
  }

  function save(kind, overwrite) {
    var path = $("path").value.trim();
    if (!path) { status("give a file name (relative to the playground's folder), such as bridge.json", true); return; }
    var doc;
    try { doc = kind === "structure" ? structureDoc() : episodeDoc(); } catch (e) { fail(e); return; }
    busy(true);
    api("POST", "/api/save", { path: path, kind: kind, document: doc, overwrite: !!overwrite })
      .then(function (r) {
        busy(false);
        status("saved " + r.path + " (" + r.kind + (r.outcome ? ", " + r.outcome : "") + ", " + r.bytes + " bytes)");
        $("status").setAttribute("data-saved", r.path);
        listFiles();
      })
      .catch(function (err) {
        busy(false);
        if (err.status === 409 && !overwrite && window.confirm(err.message + "\n\nReplace it?")) { save(kind, true); return; }
        fail(err);
      });
  }

  function openPath() {
    var path = $("path").value.trim();
    if (!path) { status("give the name of a .json file of the playground's folder", true); return; }
    busy(true);
    api("GET", "/api/open?path=" + encodeURIComponent(path)).then(function (d) { busy(false); session(d); }).catch(fail);
  }

  function upload(ev) {
    var file = ev.target.files[0];
    if (!file) { return; }
    file.text().then(function (text) {
      busy(true);
      return api("POST", "/api/open", { text: text, name: file.name });
    }).then(function (d) { busy(false); session(d); }).catch(fail);
    ev.target.value = "";
  }

  function download() {
    var kind = st.cursor > 0 || st.kind === "episode" ? "episode" : "structure", doc;
    try { doc = kind === "episode" ? episodeDoc() : structureDoc(); } catch (e) { kind = "structure"; doc = structureDoc(); }
    var blob = new Blob([JSON.stringify(doc, null, 1) + "\n"], { type: "application/json" });
    var a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = ($("path").value.trim().split("/").pop() || ("playground-" + kind + ".json"));
    document.body.appendChild(a);
    a.click();
    setTimeout(function () { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
    status("downloaded the " + kind);
  }

  function listFiles() {
    api("GET", "/api/files").then(function (d) {
      var dl = $("file-list");
      dl.textContent = "";
      d.files.forEach(function (f) { var o = document.createElement("option"); o.value = f; dl.appendChild(o); });
    }).catch(function () {});
  }

  function newSetup(ev) {
    if (ev) { ev.preventDefault(); }
    busy(true);
    api("GET", "/api/new?setup=" + encodeURIComponent($("setup").value) + "&gap=" + encodeURIComponent($("gap").value))
      .then(function (d) { busy(false); $("path").value = ""; session(d); }).catch(fail);
  }

  function setupChanged() {
    var s = st.setups.filter(function (x) { return x.name === $("setup").value; })[0];
    if (s && s.gaps) {
      $("gap").min = String(s.gaps[0]);
      $("gap").max = String(s.gaps[1]);
      var g = parseInt($("gap").value, 10);
      if (!(g >= s.gaps[0] && g <= s.gaps[1])) { $("gap").value = String(Math.min(Math.max(3, s.gaps[0]), s.gaps[1])); }
    }
  }

  // ------------------------------------------------------------------ wiring

  function wire() {
    var svg = $("stage");
    svg.addEventListener("mousemove", function (ev) { if (st.history.length) { updateHover(worldPoint(ev)); } });
    svg.addEventListener("mouseleave", function () { st.hover = null; st.lastPoint = null; drawGhost(); hoverInfo(); });
    svg.addEventListener("click", function (ev) {
      if (!st.history.length) { return; }
      updateHover(worldPoint(ev));
      st.clickAt = performance.now();
      act(placeAction());
    });
    svg.addEventListener("wheel", function (ev) {
      if (!st.hover) { return; }
      ev.preventDefault();
      st.variant += ev.deltaY > 0 ? 1 : -1;
      drawGhost(); hoverInfo();
    }, { passive: false });
    $("setup-form").addEventListener("submit", newSetup);
    $("setup").addEventListener("change", setupChanged);
    $("undo").addEventListener("click", function () { stop(); show(st.cursor - 1); });
    $("redo").addEventListener("click", function () { stop(); show(st.cursor + 1); });
    $("first").addEventListener("click", function () { stop(); show(0); });
    $("last").addEventListener("click", function () { stop(); show(st.history.length - 1); });
    $("play").addEventListener("click", play);
    $("slider").addEventListener("input", function () { stop(); show(parseInt($("slider").value, 10)); });
    $("release").addEventListener("click", function () { act({ robot: st.robot, release: true }); });
    $("stay").addEventListener("click", function () { act({ robot: st.robot, stay: true }); });
    $("finish").addEventListener("click", finish);
    $("cancel").addEventListener("click", cancel);
    $("open").addEventListener("click", openPath);
    $("save-structure").addEventListener("click", function () { save("structure"); });
    $("save-episode").addEventListener("click", function () { save("episode"); });
    $("upload").addEventListener("change", upload);
    $("download").addEventListener("click", download);
    $("hold").addEventListener("change", hoverInfo);
    ["show-forces", "show-grid", "crop"].forEach(function (id) { $(id).addEventListener("change", draw); });
    $("show-mask").addEventListener("change", function () {
      if ($("show-mask").checked) { refreshMask(); } else { st.mask = null; $("mask-info").textContent = ""; $("mask-list").textContent = ""; drawMask(); }
    });
    window.addEventListener("resize", function () { if (st.history.length) { draw(); } });
    document.addEventListener("keydown", function (ev) {
      var tag = (ev.target && ev.target.tagName) || "";
      if (tag === "INPUT" || tag === "SELECT" || tag === "TEXTAREA") { return; }
      var k = ev.key, ctrl = ev.ctrlKey || ev.metaKey;
      if (ctrl && (k === "z" || k === "Z")) { ev.preventDefault(); stop(); show(st.cursor + (ev.shiftKey ? 1 : -1)); }
      else if (ctrl && (k === "y" || k === "Y")) { ev.preventDefault(); stop(); show(st.cursor + 1); }
      else if (k === "[" || k === "]") { st.variant += k === "]" ? 1 : -1; drawGhost(); hoverInfo(); }
      else if (k >= "1" && k <= "9" && parseInt(k, 10) <= st.palette.length) { selectShape(parseInt(k, 10) - 1); }
      else if (k === "r") { st.robot = (st.robot + 1) % Math.max(1, frame().scene.holds.length); robotsPanel(); drawGhost(); hoverInfo(); }
      else if (k === "h") { $("hold").checked = !$("hold").checked; hoverInfo(); }
      else if (k === "m") { $("show-mask").click(); }
      else if (k === "f") { $("show-forces").click(); }
      else if (k === " ") { ev.preventDefault(); play(); }
      else if (k === "ArrowLeft") { stop(); show(st.cursor - 1); }
      else if (k === "ArrowRight") { stop(); show(st.cursor + 1); }
      else if (k === "Home") { stop(); show(0); }
      else if (k === "End") { stop(); show(st.history.length - 1); }
    });
  }

  function start() {
    wire();
    busy(true);
    Promise.all([api("GET", "/api/info"), api("GET", "/api/setups")]).then(function (r) {
      st.info = r[0];
      st.setups = r[1].setups;
      var sel = $("setup");
      st.setups.forEach(function (s) { var o = document.createElement("option"); o.value = s.name; o.textContent = s.name; sel.appendChild(o); });
      sel.value = r[0].start.setup || r[1].default;
      if (r[0].start.gap) { $("gap").value = String(r[0].start.gap); }
      setupChanged();
      $("budget").max = String(r[0].max_plan_budget);
      $("budget").value = String(r[0].default_plan_budget);
      listFiles();
      if (r[0].start.path) {
        $("path").value = r[0].start.path;
        return api("GET", "/api/open?path=" + encodeURIComponent(r[0].start.path));
      }
      return api("GET", "/api/new?setup=" + encodeURIComponent(sel.value) + "&gap=" + encodeURIComponent($("gap").value));
    }).then(function (d) { busy(false); session(d); document.body.setAttribute("data-ready", "1"); }).catch(fail);
  }

  // for tests and the curious: the state shown, and the page's coordinates of a point of the scene
  window.drystonePlayground = {
    frame: function () { return frame(); },
    history: function () { return st.history.length; },
    cursor: function () { return st.cursor; },
    candidate: function () { var c = chosen(); return c ? { kind: c.kind, cells: c.cells, fits: c.fits } : null; },
    clientPoint: function (x, y) {
      var svg = $("stage"), pt = svg.createSVGPoint();
      pt.x = x; pt.y = -y;
      var p = pt.matrixTransform(svg.getScreenCTM());
      return [p.x, p.y];
    }
  };

  start();
})();
