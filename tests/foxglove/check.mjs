#!/usr/bin/env node
// Opens one MCAP flight log, or a live flight served by `ghv run --live` (the Foxglove
// WebSocket protocol), in the real Foxglove Studio 1.48 web bundle (headless Chromium,
// puppeteer-core) with a given layout and checks what a person would see: Foxglove's Problems
// list, console errors, the Plot panels' curves, the Map panel's track, the 3D panel's vehicle.
//
//   node tests/foxglove/check.mjs --mcap RUN.mcap --layout configs/foxglove/ghv_flight.json \
//        --out DIR [--timeout-s 180] [--preload-s 45] [--surface-times-s A,B] [--expect-start-s S]
//   node tests/foxglove/check.mjs --ws ws://127.0.0.1:8765 --layout ... --out DIR [--live-s 20]
//
// Exit codes: 0 every check passed; 1 at least one finding failed; 2 usage error;
// 3 the harness itself could not finish (time-out, browser or page failure).
// Writes DIR/foxglove_check.json (every finding), DIR/foxglove_full.png, DIR/foxglove_problems.png
// and per-panel crops DIR/foxglove_panel_<id>.png. See README.md.
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";

import puppeteer from "puppeteer-core";

import { startServer } from "./serve.mjs";

const HERE = path.dirname(fileURLToPath(import.meta.url));
const USAGE =
  "usage: node tests/foxglove/check.mjs (--mcap RUN.mcap | --ws ws://HOST:PORT [--live-s 20]) --layout LAYOUT.json --out DIR " +
  "[--timeout-s 180] [--preload-s TIMEOUT/4] [--chromium /usr/bin/chromium] [--width 1600 --height 1000] " +
  "[--allow-console-error REGEX]... [--surface-times-s A,B] [--expect-start-s SECONDS_SINCE_1970 [--expect-start-within-s 1]]";

// A light-grey 1x1 PNG served for every map tile: the network is closed, and a tile that
// fails would log a console error that has nothing to do with the log under test.
const TILE_PNG = Buffer.from(
  "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGN48eIJAAVwArWgv+PpAAAAAElFTkSuQmCC",
  "base64",
);

// Pixel thresholds (see README.md, "What it checks").
const MIN_PLOT_PIXELS = 20; // saturated pixels drawn by the curves of one Plot panel (a flat line 10 px long)
const MIN_MAP_PIXELS = 40; // saturated pixels of the track on the (grey) map
// A live source has no block cache, and Foxglove 1.48's Map panel draws the track only from
// preloaded blocks: live, it shows the newest fix, a marker of about 36 pixels.
const MIN_MAP_MARKER_PIXELS = 20;
const MIN_VEHICLE_PIXELS = 150; // vehicle-coloured pixels (airframe or surfaces) in a 3D panel
const MIN_VEHICLE_DIFF_PIXELS = 150; // pixels that change when the vehicle topic is hidden
// The winged cone at the first frame, before any seek or play: its blue-grey airframe and its
// orange surfaces, in the main 3D panel.
const MIN_FIRST_FRAME_AIRFRAME_PIXELS = 1000;
const MIN_FIRST_FRAME_SURFACE_PIXELS = 40;
// Two moments of a flight whose elevons differ: pixels whose surface colouring changes in the
// close-up 3D panel, while the airframe (fixed in a camera that follows base_link) stays put.
const MIN_SURFACE_CHANGE_PIXELS = 60;
const MAX_AIRFRAME_CHANGE_FRACTION = 0.2;
// Plot x labels: Foxglove draws them in its monospace font at 10 px (6 px a character, the
// default when the first label cannot calibrate it); two labels that touch or overlap make one
// run of ink wider than the widest label can be.
const LABEL_CHAR_PX = 6;
// A message reaching the panels this long after the player's clock passed its receive time is
// a clock mismatch, not a browser catching up.
const MAX_VIEWER_LAG_S = 30;

function parseArgs(argv) {
  const o = { timeoutS: 180, preloadS: undefined, liveS: 20, chromium: "/usr/bin/chromium", width: 1600, height: 1000, allow: [], surfaceTimes: undefined, expectStartS: undefined, expectStartWithinS: 1 };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    const v = argv[i + 1];
    const need = () => {
      if (v == undefined) throw new Error(`${k} needs a value`);
      i++;
      return v;
    };
    switch (k) {
      case "--mcap": o.mcap = need(); break;
      case "--ws": o.ws = need(); break;
      case "--live-s": o.liveS = Number(need()); break;
      case "--layout": o.layout = need(); break;
      case "--out": o.out = need(); break;
      case "--timeout-s": o.timeoutS = Number(need()); break;
      case "--preload-s": o.preloadS = Number(need()); break;
      case "--chromium": o.chromium = need(); break;
      case "--width": o.width = Number(need()); break;
      case "--height": o.height = Number(need()); break;
      case "--allow-console-error": o.allow.push(new RegExp(need())); break;
      case "--surface-times-s": o.surfaceTimes = need().split(",").map(Number); break;
      case "--expect-start-s": o.expectStartS = Number(need()); break;
      case "--expect-start-within-s": o.expectStartWithinS = Number(need()); break;
      case "-h": case "--help": console.log(USAGE); process.exit(0); break;
      default: throw new Error(`unknown argument ${k}`);
    }
  }
  if (!o.mcap === !o.ws) throw new Error("give one of --mcap and --ws");
  if (o.ws && !/^wss?:\/\//.test(o.ws)) throw new Error(`--ws wants a ws:// URL, not ${o.ws}`);
  if (!(o.liveS > 0)) throw new Error("--live-s must be a positive number");
  if (!o.layout || !o.out) throw new Error("--layout and --out are required");
  if (!(o.timeoutS > 0)) throw new Error("--timeout-s must be a positive number");
  if (o.surfaceTimes && !(o.surfaceTimes.length === 2 && o.surfaceTimes.every((t) => t >= 0))) throw new Error("--surface-times-s wants two times A,B (s from the start)");
  if (o.surfaceTimes && o.ws) throw new Error("--surface-times-s seeks: it needs --mcap");
  if (o.expectStartS != undefined && !(o.expectStartS >= 0)) throw new Error("--expect-start-s wants seconds since 1970");
  o.preloadS ??= Math.round(0.25 * o.timeoutS);
  for (const f of [o.mcap, o.layout, o.chromium].filter((x) => x != undefined)) {
    if (!fs.existsSync(f)) throw new Error(`no such file: ${f}`);
  }
  return o;
}

let opts;
try {
  opts = parseArgs(process.argv.slice(2));
} catch (e) {
  console.error(`check.mjs: ${e.message}\n${USAGE}`);
  process.exit(2);
}

const t0 = Date.now();
const deadline = t0 + opts.timeoutS * 1000;
const outDir = path.resolve(opts.out);
fs.mkdirSync(outDir, { recursive: true });
const layoutJson = JSON.parse(fs.readFileSync(opts.layout, "utf8"));

/** Every finding: {check, ok, message, ...details}. `ok: false` fails the run. */
const findings = [];
const report = {
  mcap: opts.mcap && path.resolve(opts.mcap),
  ws: opts.ws,
  layout: path.resolve(opts.layout),
  foxglove: "@foxglove/studio-base@" + JSON.parse(fs.readFileSync(path.join(HERE, "node_modules/@foxglove/studio-base/package.json"), "utf8")).version,
  chromium: undefined,
  started: new Date(t0).toISOString(),
  stage: "start",
  timings_s: {},
  findings,
  screenshots: {},
};
function finding(f) {
  findings.push(f);
  console.log(`${f.ok ? "ok  " : "FAIL"} ${f.check}: ${f.message}`);
}
function stage(name) {
  report.timings_s[report.stage] = Number(((Date.now() - t0) / 1000).toFixed(1));
  report.stage = name;
}
function remainingMs() {
  return deadline - Date.now();
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

let browser;
let server;
let userDataDir;
let finished = false;

function writeReport(exitCode) {
  report.timings_s[report.stage] = Number(((Date.now() - t0) / 1000).toFixed(1));
  report.elapsed_s = Number(((Date.now() - t0) / 1000).toFixed(1));
  report.exit_code = exitCode;
  report.passed = exitCode === 0;
  fs.writeFileSync(path.join(outDir, "foxglove_check.json"), JSON.stringify(report, null, 2) + "\n");
}

async function cleanup() {
  try {
    await browser?.close();
  } catch {
    browser?.process()?.kill("SIGKILL");
  }
  server?.close();
  server?.closeAllConnections?.();
  if (userDataDir) fs.rmSync(userDataDir, { recursive: true, force: true });
}

async function finish(exitCode) {
  if (finished) return;
  finished = true;
  writeReport(exitCode);
  const failed = findings.filter((f) => !f.ok).length;
  console.log(
    `foxglove check: ${exitCode === 0 ? "PASS" : exitCode === 1 ? "FAIL" : "ERROR"} ` +
      `(${findings.length - failed} ok, ${failed} failed, ${report.elapsed_s} s) -> ${path.join(outDir, "foxglove_check.json")}`,
  );
  await cleanup();
  process.exit(exitCode);
}

// A hang anywhere is a failure with the stage it hung in.
const watchdog = setTimeout(() => {
  finding({ check: "harness", ok: false, message: `timed out after ${opts.timeoutS} s during stage "${report.stage}"` });
  void finish(3);
}, opts.timeoutS * 1000 + 2000);
watchdog.unref();

/** Polls `fn` (async, returns a truthy value when done) until it succeeds or `ms` pass. */
async function waitFor(what, fn, ms = remainingMs(), everyMs = 500) {
  const until = Math.min(deadline, Date.now() + ms);
  let last;
  for (;;) {
    last = await fn();
    if (last) return last;
    if (Date.now() > until) throw new Error(`timed out waiting for ${what}`);
    await sleep(everyMs);
  }
}

// ---------------------------------------------------------------- in-page probes
// Foxglove keeps its state in React contexts (zustand stores). These probes find them by walking
// the React 17 fiber tree from the root and read them the way the app's own hooks do.
const PROBES = `
window.__ghvProbe = (() => {
  // The recorder's colours under the 3D panel's lighting: the airframe rgb(0.50, 0.58, 0.72), a
  // blue-grey (hue about 220 deg, b > g >= r); the elevons and rudder rgb(0.95, 0.45, 0.10), an
  // orange (hue 8-45 deg, r > g > b). "vehicle" is either.
  function classify(R, G, B, mode) {
    const mx = Math.max(R, G, B);
    if (mode === "surface" || mode === "vehicle") {
      if (mx === R && R > 90 && G > B + 8 && R - B > 70) {
        const hue = (60 * (G - B)) / (R - B);
        if (hue >= 8 && hue <= 45) return true;
      }
    }
    if (mode === "airframe" || mode === "vehicle") {
      // (at most half saturated: Foxglove's own blue, rgb(36, 142, 255), is not the airframe)
      if (mx === B && B > 90 && G >= R && B - R >= 28 && B - R <= 0.5 * B) {
        const hue = 240 - (60 * (G - R)) / (B - R);
        if (hue >= 200 && hue <= 240) return true;
      }
    }
    return false;
  }
  function findContext(pred) {
    const rootEl = document.getElementById("root");
    const root = rootEl && rootEl._reactRootContainer && rootEl._reactRootContainer._internalRoot &&
      rootEl._reactRootContainer._internalRoot.current;
    const stack = root ? [root] : [];
    while (stack.length) {
      const f = stack.pop();
      const v = f.memoizedProps && f.memoizedProps.value;
      if (f.type && f.type._context && v != undefined) {
        try { if (pred(v)) return v; } catch (e) {}
      }
      if (f.sibling) stack.push(f.sibling);
      if (f.child) stack.push(f.child);
    }
    return undefined;
  }
  const cache = {};
  function get(name, pred) {
    if (!cache[name]) cache[name] = findContext(pred);
    return cache[name];
  }
  const isStore = (v, key) => typeof v.getState === "function" && v.getState() != undefined && key(v.getState());
  const pipeline = () => get("pipeline", (v) => isStore(v, (s) => s.public && s.public.playerState));
  const panelState = () => get("panelState", (v) => isStore(v, (s) => s.settingsTrees != undefined));
  const workspace = () => get("workspace", (v) => isStore(v, (s) => "sidebarItem" in s && "leftSidebarOpen" in s));
  const layout = () => get("layout", (v) => v.actions && typeof v.actions.savePanelConfigs === "function" && typeof v.actions.getCurrentLayoutState === "function");
  const sec = (t) => (t == undefined ? undefined : t.sec + t.nsec / 1e9);
  function errText(e) {
    if (e == undefined) return undefined;
    return String((e && e.message) || e);
  }
  return {
    snapshot() {
      const p = pipeline();
      if (!p) return { found: false };
      const st = p.getState().public.playerState;
      const a = st.activeData;
      const prog = st.progress || {};
      return {
        found: true,
        presence: st.presence,
        name: st.name,
        problems: (st.problems || []).map((x) => ({ severity: x.severity, message: x.message, error: errText(x.error), tip: x.tip })),
        start_s: a && sec(a.startTime),
        end_s: a && sec(a.endTime),
        current_s: a && sec(a.currentTime),
        isPlaying: a && a.isPlaying,
        topics: a ? a.topics.map((t) => ({ name: t.name, schemaName: t.schemaName })) : [],
        loaded: (prog.fullyLoadedFractionRanges || []).map((r) => [r.start, r.end]),
      };
    },
    seek(s) {
      const pub = pipeline().getState().public;
      const t = { sec: Math.floor(s), nsec: Math.round((s - Math.floor(s)) * 1e9) };
      pub.seekPlayback(t);
    },
    play() { pipeline().getState().public.startPlayback(); },
    pause() { pipeline().getState().public.pausePlayback(); },
    _pipelineForTrace() { return pipeline(); },
    settingsErrors() {
      const ps = panelState();
      if (!ps) return undefined;
      const out = [];
      const trees = ps.getState().settingsTrees || {};
      for (const [panelId, tree] of Object.entries(trees)) {
        const walk = (nodes, p) => {
          for (const [key, node] of Object.entries(nodes || {})) {
            if (!node) continue;
            const here = p.concat(key);
            if (node.error) out.push({ panelId, path: here.join(" > "), label: node.label, error: String(node.error) });
            walk(node.children, here);
          }
        };
        walk(tree && tree.nodes, []);
      }
      return out;
    },
    settingsNodes(panelId) {
      const ps = panelState();
      const tree = ps && ps.getState().settingsTrees[panelId];
      const out = [];
      const walk = (nodes, p) => {
        for (const [key, node] of Object.entries(nodes || {})) {
          if (!node) continue;
          const here = p.concat(key);
          out.push({ path: here.join(" > "), label: node.label, visible: node.visible, error: node.error });
          walk(node.children, here);
        }
      };
      walk(tree && tree.nodes, []);
      return out;
    },
    sidebarState() {
      const w = workspace();
      if (!w) return undefined;
      const st = w.getState();
      return { sidebarItem: st.sidebarItem, leftSidebarOpen: st.leftSidebarOpen, rightSidebarOpen: st.rightSidebarOpen };
    },
    setSidebar(state) {
      const w = workspace();
      if (w && state) w.setState(state);
    },
    closeSidebar() {
      const w = workspace();
      if (!w) return false;
      w.setState({ sidebarItem: undefined, leftSidebarOpen: false, rightSidebarOpen: false });
      return true;
    },
    // What the panel settings sidebar does when a field is edited: the panel's own handler.
    settingsUpdate(panelId, path, value, input) {
      const tree = panelState().getState().settingsTrees[panelId];
      if (!tree || typeof tree.actionHandler !== "function") return false;
      tree.actionHandler({ action: "update", payload: { path, value, input } });
      return true;
    },
    panelConfig(id) {
      const s = layout().actions.getCurrentLayoutState();
      return s.selectedLayout && s.selectedLayout.data && s.selectedLayout.data.configById[id];
    },
    savePanelConfig(id, config) {
      layout().actions.savePanelConfigs({ configs: [{ id, config, override: true }] });
    },
    // Pixel analysis on full-window screenshots decoded once in the page (rectangles are in
    // page pixels; the viewport's device scale factor is 1).
    async load(name, b64) {
      const img = new Image();
      img.src = "data:image/png;base64," + b64;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.width; c.height = img.height;
      const ctx = c.getContext("2d");
      ctx.drawImage(img, 0, 0);
      (cache.images ??= {})[name] = { canvas: c, data: ctx.getImageData(0, 0, c.width, c.height) };
      return { width: c.width, height: c.height };
    },
    // Crops of the same rectangle from several images, side by side with a 6 px gap.
    composite(names, r) {
      const c = document.createElement("canvas");
      c.width = names.length * r.width + (names.length - 1) * 6; c.height = r.height;
      const ctx = c.getContext("2d");
      ctx.fillStyle = "#ffffff";
      ctx.fillRect(0, 0, c.width, c.height);
      names.forEach((n, k) => ctx.drawImage(cache.images[n].canvas, r.x, r.y, r.width, r.height, k * (r.width + 6), 0, r.width, r.height));
      return c.toDataURL("image/png").split(",")[1];
    },
    crop(name, r) {
      const src = cache.images[name].canvas;
      const c = document.createElement("canvas");
      c.width = r.width; c.height = r.height;
      c.getContext("2d").drawImage(src, r.x, r.y, r.width, r.height, 0, 0, r.width, r.height);
      return c.toDataURL("image/png").split(",")[1];
    },
    count(name, r, excludes, mode) {
      const { data } = cache.images[name];
      const W = data.width, d = data.data;
      let n = 0, total = 0;
      for (let y = r.y; y < Math.min(r.y + r.height, data.height); y++) {
        for (let x = r.x; x < Math.min(r.x + r.width, W); x++) {
          if (excludes.some((e) => x >= e.x && x < e.x + e.width && y >= e.y && y < e.y + e.height)) continue;
          total++;
          const i = 4 * (y * W + x);
          const R = d[i], G = d[i + 1], B = d[i + 2];
          const mx = Math.max(R, G, B), mn = Math.min(R, G, B);
          if (mode === "saturated") {
            if (mx - mn > 60) n++;
          } else if (classify(R, G, B, mode)) {
            n++;
          }
        }
      }
      return { pixels: n, of: total };
    },
    // Pixels classified as mode in one image and not in the other, and the union of both.
    maskDiff(nameA, nameB, r, mode) {
      const a = cache.images[nameA].data, b = cache.images[nameB].data;
      let changed = 0, union = 0;
      for (let y = r.y; y < Math.min(r.y + r.height, a.height); y++) {
        for (let x = r.x; x < Math.min(r.x + r.width, a.width); x++) {
          const i = 4 * (y * a.width + x);
          const inA = classify(a.data[i], a.data[i + 1], a.data[i + 2], mode);
          const inB = classify(b.data[i], b.data[i + 1], b.data[i + 2], mode);
          if (inA !== inB) changed++;
          if (inA || inB) union++;
        }
      }
      return { changed, union };
    },
    // Runs of x-label ink along the bottom text band of a chart canvas: grey, unsaturated
    // pixels (Foxglove's secondary text colour, anti-aliased) in the lowest band of rows that
    // holds any, leaving out vertical lines that cross the band (the time cursor, grid lines);
    // ink closer than 4 px is one label (the gaps between a label's characters are at most 3 px,
    // chart.js keeps labels at least 3 px plus their side bearings apart).
    xLabelRuns(name, r) {
      const { data } = cache.images[name];
      const W = data.width, d = data.data;
      const ink = (x, y) => {
        const i = 4 * (y * W + x);
        const R = d[i], G = d[i + 1], B = d[i + 2];
        return Math.max(R, G, B) < 235 && Math.max(R, G, B) - Math.min(R, G, B) < 30;
      };
      const y0 = Math.max(r.y, r.y + r.height - 30), y1 = r.y + r.height - 1;
      const line = [];
      for (let x = r.x; x < r.x + r.width; x++) {
        let n = 0;
        for (let y = y0; y <= y1; y++) if (ink(x, y)) n++;
        line.push(n >= 0.8 * (y1 - y0 + 1));
      }
      const rowInk = (y) => {
        let n = 0;
        for (let x = r.x; x < r.x + r.width; x++) if (!line[x - r.x] && ink(x, y)) n++;
        return n;
      };
      let bottom = y1;
      while (bottom > y0 && rowInk(bottom) < 3) bottom--;
      if (rowInk(bottom) < 3) return { runs: [], band: undefined };
      let top = bottom;
      while (top > y0 && rowInk(top - 1) >= 3) top--;
      const cols = [];
      for (let x = r.x; x < r.x + r.width; x++) {
        let any = false;
        for (let y = top; y <= bottom && !any; y++) any = !line[x - r.x] && ink(x, y);
        cols.push(any);
      }
      const runs = [];
      let start = -1, lastInk = -10;
      for (let k = 0; k < cols.length; k++) {
        if (!cols[k]) continue;
        if (start < 0 || k - lastInk > 4) {
          if (start >= 0) runs.push({ x: r.x + start, width: lastInk - start + 1 });
          start = k;
        }
        lastInk = k;
      }
      if (start >= 0) runs.push({ x: r.x + start, width: lastInk - start + 1 });
      return { runs, band: { top, bottom } };
    },
    // The "Start time" of the Data source sidebar, as a person reads it.
    startTimeText() {
      const label = [...document.querySelectorAll("span, p, div")].find((e) => e.childElementCount === 0 && /^Start time$/i.test((e.textContent || "").trim()));
      if (!label) return undefined;
      let box = label.parentElement;
      return box ? (box.innerText || "").replace(/^Start time/i, "").trim() : undefined;
    },
    diff(nameA, nameB, r) {
      const a = cache.images[nameA].data, b = cache.images[nameB].data;
      let n = 0;
      for (let y = r.y; y < Math.min(r.y + r.height, a.height); y++) {
        for (let x = r.x; x < Math.min(r.x + r.width, a.width); x++) {
          const i = 4 * (y * a.width + x);
          const dd = Math.max(Math.abs(a.data[i] - b.data[i]), Math.abs(a.data[i + 1] - b.data[i + 1]), Math.abs(a.data[i + 2] - b.data[i + 2]));
          if (dd > 40) n++;
        }
      }
      return { pixels: n, of: r.width * r.height };
    },
  };
})();
`;

// Rectangles (page coordinates) of a panel and of its parts, found in the DOM.
async function panelGeometry(page, panelId) {
  return await page.evaluate((id) => {
    const el = [...document.querySelectorAll('[data-testid^="panel-mouseenter-container "]')].find(
      (e) => e.getAttribute("data-testid") === `panel-mouseenter-container ${id}`,
    );
    if (!el) return undefined;
    const rect = (e) => {
      const r = e.getBoundingClientRect();
      return { x: r.x, y: r.y, width: r.width, height: r.height };
    };
    const header = el.querySelector("header");
    const canvases = [...el.querySelectorAll("canvas")].map(rect).filter((r) => r.width > 20 && r.height > 20);
    canvases.sort((a, b) => b.width * b.height - a.width * a.height);
    const leaflet = el.querySelector(".leaflet-container");
    const controls = [...el.querySelectorAll(".leaflet-control")].map(rect);
    // Plot legend: the toggle button (the first button below the panel header) and the grid of
    // rows, one per series, each a "Toggle visibility" checkbox swatch and a label. A row may be a
    // `display: contents` grid item without a box: then its children's boxes are taken.
    const legend = [];
    const toggle = [...el.querySelectorAll("button")].find((b) => !header || !header.contains(b));
    if (toggle) legend.push(rect(toggle));
    const boxes = [...el.querySelectorAll('input[type="checkbox"]')].filter((c) => !header || !header.contains(c));
    let grid = boxes[0]?.parentElement;
    while (grid && grid !== el && !boxes.every((c) => grid.contains(c))) grid = grid.parentElement;
    if (grid && grid !== el && boxes.length) {
      const g = rect(grid);
      if (g.width > 0 && g.height > 0) legend.push(g);
      for (const row of grid.children) {
        const r = rect(row);
        if (r.width > 0 && r.height > 0) legend.push(r);
        else for (const c of row.children) legend.push(rect(c));
      }
    }
    const labels = boxes;
    // Legend rows that do not fit in the panel (cut by its bottom or right edge).
    const box = rect(el);
    const cut = boxes.filter((c) => {
      const r = rect(c.closest("div") ?? c);
      return r.y + r.height > box.y + box.height + 0.5 || r.x + r.width > box.x + box.width + 0.5;
    }).length;
    return {
      legend_cut: cut,
      panel: rect(el),
      header: header ? rect(header) : undefined,
      canvas: canvases[0],
      leaflet: leaflet ? rect(leaflet) : undefined,
      controls,
      legend,
      legend_rows: labels.length,
      text: (el.innerText || "").slice(0, 400),
    };
  }, panelId);
}

function intersect(a, b) {
  const x = Math.max(a.x, b.x);
  const y = Math.max(a.y, b.y);
  const w = Math.min(a.x + a.width, b.x + b.width) - x;
  const h = Math.min(a.y + a.height, b.y + b.height) - y;
  return w > 0 && h > 0 ? { x, y, width: w, height: h } : undefined;
}
function clipOf(r) {
  return { x: Math.floor(r.x), y: Math.floor(r.y), width: Math.max(1, Math.floor(r.width)), height: Math.max(1, Math.floor(r.height)) };
}
function relTo(clip, rects) {
  return rects.map((r) => intersect(clip, r)).filter(Boolean).map((r) => ({ x: r.x - clip.x, y: r.y - clip.y, width: r.width, height: r.height }));
}
function safeName(id) {
  return id.replace(/[^A-Za-z0-9_-]+/g, "_");
}

async function shot(page, name, clip) {
  const file = path.join(outDir, name);
  const b64 = await page.screenshot({ encoding: "base64", ...(clip ? { clip: clipOf(clip) } : {}) });
  fs.writeFileSync(file, Buffer.from(b64, "base64"));
  report.screenshots[name.replace(/\.png$/, "")] = file;
  return b64;
}

async function main() {
  stage("server");
  const routes = { "/layout.json": path.resolve(opts.layout), "/favicon.ico": path.join(HERE, "host.html") };
  if (opts.mcap) routes["/run.mcap"] = path.resolve(opts.mcap);
  server = (await startServer({ routes })).server;
  const port = server.address().port;
  const base = `http://127.0.0.1:${port}`;
  const deepLink = opts.ws
    ? `${base}/?ds=foxglove-websocket&ds.url=${encodeURIComponent(opts.ws)}`
    : `${base}/?ds=remote-file&ds.url=${encodeURIComponent(base + "/run.mcap")}`;
  report.deep_link = deepLink;

  stage("browser");
  userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "ghv-foxglove-"));
  browser = await puppeteer.launch({
    executablePath: opts.chromium,
    headless: true,
    userDataDir,
    defaultViewport: { width: opts.width, height: opts.height },
    timeout: Math.max(1000, remainingMs()),
    protocolTimeout: Math.max(10000, remainingMs()),
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
      ...(process.env.GHV_EXTRA_FLAGS ? process.env.GHV_EXTRA_FLAGS.split(" ") : []),
      `--window-size=${opts.width},${opts.height}`,
    ],
  });
  report.chromium = await browser.version();
  const page = await browser.newPage();

  // Console errors (page and its workers), uncaught exceptions, and outside requests.
  const consoleErrors = [];
  const viewerLag = [];
  const external = { tiles: 0, other: [] };
  page.on("console", async (msg) => {
    // Foxglove's message-order tracker warns when messages are stamped far from the player's
    // clock (a live viewer of a log on another clock): counted as an error here.
    if (msg.type() === "warn" && /receiveTime very different/.test(msg.text())) {
      let info = "";
      try {
        // The tracker's details: the player's time and the message's, in seconds.
        const parts = await Promise.all(msg.args().map((a) => a.evaluate((v) => {
          if (typeof v !== "object" || v == undefined) return String(v);
          const sec = (t) => (t && t.sec != undefined ? (t.sec + t.nsec / 1e9).toFixed(3) : undefined);
          return `currentTime ${sec(v.currentTime)} messageTime ${sec(v.messageTime)} lastSeekTime ${v.lastSeekTime}`;
        })));
        info = parts.slice(1).join(" ");
      } catch {
        // keep the text alone
      }
      // Foxglove's message-order tracker compares each message's receive time with the player's
      // clock when the message reaches the panels. A clock mismatch (messages filed at 1970, or
      // on another clock than the time frames) is an error; a viewer whose main thread falls a
      // second or two behind the flight it watches (a busy browser catching up) is reported.
      const m = /currentTime ([0-9.]+) messageTime ([0-9.]+)/.exec(info);
      const drift = m ? Math.abs(Number(m[1]) - Number(m[2])) : Infinity;
      const text = `warning: ${msg.text().replace(/ \[object Object\]$/, "")}${info ? `: ${info}` : ""}`;
      if (drift > MAX_VIEWER_LAG_S) consoleErrors.push({ text, url: msg.location()?.url, stage: report.stage });
      else viewerLag.push(drift);
      return;
    }
    if (msg.type() !== "error") return;
    let text = msg.text();
    if (text.includes("[object Object]")) {
      try {
        const parts = await Promise.all(msg.args().map((a) => a.evaluate((v) => (v instanceof Error ? v.stack : typeof v === "object" ? JSON.stringify(v, (k, x) => (x instanceof Error ? x.message : x)) : String(v)))));
        text = parts.join(" ");
      } catch {
        // keep text()
      }
    }
    const loc = msg.location();
    consoleErrors.push({ text, url: loc?.url, stage: report.stage });
  });
  page.on("pageerror", (err) => consoleErrors.push({ text: `uncaught: ${err?.stack ?? err}`, stage: report.stage }));
  // Requests leaving the machine (https: the Map panel's tiles) are answered here through the
  // DevTools Fetch domain. Only https is paused: the test server's http requests, and those of
  // Foxglove's workers reading the log, go straight through (puppeteer's page-level request
  // interception would also pause the workers' range requests, which then never complete).
  const cdp = await page.createCDPSession();
  await cdp.send("Fetch.enable", { patterns: [{ urlPattern: "https://*" }] });
  cdp.on("Fetch.requestPaused", (ev) => {
    const isImage = ev.resourceType === "Image";
    if (isImage) external.tiles++;
    else external.other.push(ev.request.url);
    void cdp
      .send("Fetch.fulfillRequest", {
        requestId: ev.requestId,
        responseCode: isImage ? 200 : 204,
        responseHeaders: [{ name: "Content-Type", value: isImage ? "image/png" : "text/plain" }],
        body: isImage ? TILE_PNG.toString("base64") : "",
      })
      .catch(() => {});
  });
  await page.evaluateOnNewDocument(PROBES);

  stage("load page");
  await page.goto(deepLink, { waitUntil: "load", timeout: Math.max(1000, remainingMs()) });
  const hostErrors = await page.evaluate(() => window.__ghv?.errors ?? ["host.js did not run"]);
  if (hostErrors.length) throw new Error(`host page: ${hostErrors.join("; ")}`);

  if (process.env.GHV_DEBUG_TRACE) {
    // Diagnosis (README, "The first frame"): the player's state and subscribed topics, every
    // 10 ms from page load, printed after the first-frame stage.
    void page.evaluate(() => {
      window.__trace = [];
      const t0 = performance.now();
      const tick = () => {
        try {
          const p = window.__ghvProbe;
          const v = p && p._pipelineForTrace && p._pipelineForTrace();
          const inner = v && v.getState().player && (v.getState().player._player || v.getState().player);
          if (inner) {
            const rec = [Math.round(performance.now() - t0), inner._state, inner._allTopics ? [...inner._allTopics].join(",") : ""];
            const last = window.__trace[window.__trace.length - 1];
            if (!last || last[1] !== rec[1] || last[2] !== rec[2]) window.__trace.push(rec);
          }
        } catch (e) {}
        if (performance.now() - t0 < 30000) setTimeout(tick, 10);
      };
      tick();
    });
  }
  stage("open data source");
  const snap = await waitFor("the data source to open (player present with data)", async () => {
    const s = await page.evaluate(() => window.__ghvProbe.snapshot());
    if (process.env.GHV_DEBUG) console.error("snapshot", JSON.stringify({ ...s, topics: s.topics?.length }));
    if (s.found && s.presence === "ERROR") return s;
    return s.found && (s.presence === "PRESENT" || s.presence === "BUFFERING") && s.end_s != undefined && s.topics.length > 0 ? s : undefined;
  });
  report.source = { presence: snap.presence, name: snap.name, start_s: snap.start_s, end_s: snap.end_s, topics: snap.topics };
  finding({ check: "data source", ok: snap.presence !== "ERROR", message: `presence ${snap.presence}, ${snap.topics.length} topics, ${(snap.end_s - snap.start_s).toFixed(1)} s of log` });
  if (opts.expectStartS != undefined) {
    // The timeline starts at the flight's real start (log time = epoch + simulated time).
    const off = snap.start_s - opts.expectStartS;
    report.start = { start_s: snap.start_s, expected_s: opts.expectStartS, iso: new Date(snap.start_s * 1000).toISOString() };
    finding({ check: "start date", ok: Math.abs(off) < opts.expectStartWithinS, message: `the log starts at ${report.start.iso} (${off >= 0 ? "+" : ""}${off.toFixed(3)} s from the expected ${new Date(opts.expectStartS * 1000).toISOString()}, within ${opts.expectStartWithinS} s)` });
  }

  stage("first frame");
  // What a person sees on opening, before any seek or play: the main 3D panel must already
  // draw the winged cone (its airframe and its surfaces).
  const firstId = Object.keys(layoutJson.configById ?? {}).find((id) => id.startsWith("3D!"));
  let first;
  const firstUntil = Date.now() + 30000;
  for (;;) {
    const geo = firstId && (await panelGeometry(page, firstId));
    if (geo?.canvas) {
      const b64 = await page.screenshot({ encoding: "base64" });
      await page.evaluate((b) => window.__ghvProbe.load("first", b), b64);
      const c = clipOf(geo.canvas);
      const air = await page.evaluate((rr) => window.__ghvProbe.count("first", rr, [], "airframe"), c);
      const sur = await page.evaluate((rr) => window.__ghvProbe.count("first", rr, [], "surface"), c);
      const cur = await page.evaluate(() => window.__ghvProbe.snapshot());
      first = { airframe: air.pixels, surfaces: sur.pixels, current_s: cur.current_s - cur.start_s, isPlaying: cur.isPlaying, b64, geo };
      if ((air.pixels >= MIN_FIRST_FRAME_AIRFRAME_PIXELS && sur.pixels >= MIN_FIRST_FRAME_SURFACE_PIXELS) || Date.now() > firstUntil) break;
    } else if (Date.now() > firstUntil) {
      break;
    }
    await sleep(1000);
  }
  if (first) {
    fs.writeFileSync(path.join(outDir, "foxglove_first_frame.png"), Buffer.from(first.b64, "base64"));
    report.screenshots.foxglove_first_frame = path.join(outDir, "foxglove_first_frame.png");
    const b64 = await page.evaluate((rr) => window.__ghvProbe.crop("first", rr), clipOf(first.geo.panel));
    const file = path.join(outDir, `foxglove_first_frame_${safeName(firstId)}.png`);
    fs.writeFileSync(file, Buffer.from(b64, "base64"));
    report.screenshots[`foxglove_first_frame_${safeName(firstId)}`] = file;
  }
  if (process.env.GHV_DEBUG_TRACE) console.error("trace", JSON.stringify(await page.evaluate(() => window.__trace)));
  report.first_frame = first && { panel: firstId, airframe_pixels: first.airframe, surface_pixels: first.surfaces, at_s: first.current_s, playing: first.isPlaying };
  finding({
    check: "first frame",
    ok: !!first && first.airframe >= MIN_FIRST_FRAME_AIRFRAME_PIXELS && first.surfaces >= MIN_FIRST_FRAME_SURFACE_PIXELS,
    message: first
      ? `${firstId} at ${first.current_s.toFixed(2)} s after opening, no seek: ${first.airframe} airframe and ${first.surfaces} surface pixels (need ${MIN_FIRST_FRAME_AIRFRAME_PIXELS} and ${MIN_FIRST_FRAME_SURFACE_PIXELS})`
      : `no 3D panel canvas within 30 s`,
  });

  let after;
  if (opts.ws) {
    stage("live");
    // A live source has no preload and no seeking: watch the flight arrive for --live-s and
    // check that Foxglove's clock follows the flight's.
    const first = snap.end_s;
    await sleep(opts.liveS * 1000);
    const now = await page.evaluate(() => window.__ghvProbe.snapshot());
    const advanced = (now.end_s ?? first) - first;
    report.live = { first_s: first, last_s: now.end_s, advanced_s: Number(advanced.toFixed(3)) };
    finding({
      check: "live data",
      ok: advanced > 0.5 * opts.liveS,
      message: `the flight's clock advanced ${advanced.toFixed(1)} s in Foxglove over ${opts.liveS} s of wall time (need more than ${(0.5 * opts.liveS).toFixed(1)} s)`,
    });
    after = now;
  } else {
    stage("preload");
    // Plots and the map draw from the block cache that Foxglove preloads in the background. Wait
    // for all of it, but no longer than --preload-s: on a busy 2-core machine 1.48 preloads a
    // 60 s log in about a minute (each block re-renders every Plot), and curves drawn from part of
    // the log still prove the panel works. The fraction reached is reported.
    const preloadUntil = Date.now() + opts.preloadS * 1000;
    let covered = 0;
    for (;;) {
      const s = await page.evaluate(() => window.__ghvProbe.snapshot());
      covered = s.loaded.reduce((acc, [a, b]) => acc + (b - a), 0);
      if (process.env.GHV_DEBUG) console.error("preload", covered.toFixed(3), s.presence);
      if (covered >= 0.999 || Date.now() > preloadUntil || remainingMs() < 70000) break;
      await sleep(1000);
    }
    report.preloaded_fraction = Number(covered.toFixed(3));
    finding({
      check: "preload",
      ok: covered > 0,
      message: covered >= 0.999 ? "the whole log is in the block cache" : `${(100 * covered).toFixed(1)} % of the log preloaded after ${opts.preloadS} s (curves and track drawn from that part)`,
      fraction: report.preloaded_fraction,
    });

    stage("playback");
    // Show the flight: seek near the end, play a few seconds (messages flow to every panel), pause.
    const dur = snap.end_s - snap.start_s;
    const seekTo = snap.start_s + Math.max(0, dur - Math.min(10, 0.2 * dur));
    await page.evaluate((t) => window.__ghvProbe.seek(t), seekTo);
    await sleep(1500);
    await page.evaluate(() => window.__ghvProbe.play());
    await sleep(3000);
    await page.evaluate(() => window.__ghvProbe.pause());
    await sleep(1500);
    after = await page.evaluate(() => window.__ghvProbe.snapshot());
    const moved = after.current_s != undefined && after.current_s > seekTo - 0.5;
    finding({ check: "playback", ok: moved, message: `seeked to ${(seekTo - snap.start_s).toFixed(1)} s, played and paused at ${(after.current_s - snap.start_s).toFixed(2)} s` });

    if (opts.surfaceTimes) {
      stage("surfaces");
      // Two moments of the flight whose applied elevon deflections differ (the caller picks
      // them from the log): in the close-up 3D panel, whose camera follows base_link, the
      // airframe stays where it is and the surfaces' pixels change.
      const sidebar = await page.evaluate(() => window.__ghvProbe.sidebarState());
      await page.evaluate(() => window.__ghvProbe.closeSidebar());
      await sleep(1500);
      const ids = Object.keys(layoutJson.configById ?? {}).filter((id) => id.startsWith("3D!"));
      const shots = [];
      for (const t of opts.surfaceTimes) {
        await page.evaluate((tt) => window.__ghvProbe.seek(tt), snap.start_s + t);
        await sleep(3000);
        const b64 = await page.screenshot({ encoding: "base64" });
        const name = `surfaces_${t}`;
        await page.evaluate((n, b) => window.__ghvProbe.load(n, b), name, b64);
        const cur = await page.evaluate(() => window.__ghvProbe.snapshot());
        shots.push({ t, name, at_s: cur.current_s - cur.start_s });
      }
      report.surfaces = { times_s: opts.surfaceTimes, at_s: shots.map((x) => x.at_s), panels: {} };
      for (const id of ids) {
        const geo = await panelGeometry(page, id);
        if (!geo?.canvas) continue;
        const c = clipOf(geo.canvas);
        for (const sh of shots) {
          const b64 = await page.evaluate((n, rr) => window.__ghvProbe.crop(n, rr), sh.name, clipOf(geo.panel));
          const file = path.join(outDir, `foxglove_panel_${safeName(id)}_t${sh.t}.png`);
          fs.writeFileSync(file, Buffer.from(b64, "base64"));
          report.screenshots[`foxglove_panel_${safeName(id)}_t${sh.t}`] = file;
        }
        if (layoutJson.configById[id]?.cameraState?.distance < 50) {
          const b64 = await page.evaluate((ns, rr) => window.__ghvProbe.composite(ns, rr), shots.map((x) => x.name), clipOf(geo.panel));
          const file = path.join(outDir, "foxglove_surfaces.png");
          fs.writeFileSync(file, Buffer.from(b64, "base64"));
          report.screenshots.foxglove_surfaces = file;
        }
        const sur = await page.evaluate((a, b, rr) => window.__ghvProbe.maskDiff(a, b, rr, "surface"), shots[0].name, shots[1].name, c);
        const air = await page.evaluate((a, b, rr) => window.__ghvProbe.maskDiff(a, b, rr, "airframe"), shots[0].name, shots[1].name, c);
        report.surfaces.panels[id] = { surface_changed: sur.changed, surface_union: sur.union, airframe_changed: air.changed, airframe_union: air.union };
        const still = air.union > 0 && air.changed / air.union <= MAX_AIRFRAME_CHANGE_FRACTION;
        const close = !!layoutJson.configById[id]?.cameraState && layoutJson.configById[id].cameraState.distance < 50;
        // The close-up panel must show the change; the overview is reported.
        finding({
          check: `surfaces ${id}`,
          ok: !close || (sur.changed >= MIN_SURFACE_CHANGE_PIXELS && still),
          message: `t = ${opts.surfaceTimes.join(" s vs ")} s: ${sur.changed} pixels change surface colouring (of ${sur.union}; need ${MIN_SURFACE_CHANGE_PIXELS} in a close-up), the airframe ${air.changed} of ${air.union} (at most ${100 * MAX_AIRFRAME_CHANGE_FRACTION} %)${close ? "" : " [overview, not required]"}`,
          ...report.surfaces.panels[id],
        });
      }
      await page.evaluate((st) => window.__ghvProbe.setSidebar(st), sidebar);
      await sleep(1500);
      if (!ids.some((id) => (layoutJson.configById[id]?.cameraState?.distance ?? 1e9) < 50)) {
        finding({ check: "surfaces", ok: false, message: "the layout has no close-up 3D panel (camera distance under 50 m)" });
      }
    }
  }

  stage("problems");
  // The Problems list as a person sees it: Data source sidebar > Problems tab.
  const domProblems = await page.evaluate(async () => {
    const tab = [...document.querySelectorAll('[role="tab"]')].find((t) => /^Problems/.test((t.textContent || "").trim()));
    if (!tab) return { found: false, items: [] };
    tab.click();
    await new Promise((r) => setTimeout(r, 700));
    let box = tab;
    while (box && !box.querySelector("ul.MuiList-root") && !/No problems found/.test(box.textContent || "")) box = box.parentElement;
    const items = box ? [...box.querySelectorAll("ul.MuiList-root li .MuiListItemText-primary")].map((e) => e.textContent) : [];
    return { found: true, badge: (tab.textContent || "").replace(/^Problems/, "").trim(), items };
  });
  await shot(page, "foxglove_problems.png");
  if (opts.expectStartS != undefined) {
    // The sidebar open on the Problems tab also shows the data source's start, date and time.
    const text = await page.evaluate(() => window.__ghvProbe.startTimeText());
    const day = new Date(opts.expectStartS * 1000).toISOString().slice(0, 10);
    report.start = { ...(report.start ?? {}), sidebar_text: text };
    finding({ check: "start date", ok: !!text && text.includes(day), message: `the Data source sidebar shows start time "${text}" (want the date ${day})` });
  }
  const storeProblems = after.problems;
  report.problems = { list: domProblems.items, from_state: storeProblems };
  if (!domProblems.found) {
    finding({ check: "problems", ok: false, message: "could not find the Problems tab in the Data source sidebar" });
  }
  for (const p of storeProblems) {
    finding({ check: "problems", ok: false, message: `[${p.severity}] ${p.message}${p.error && !p.message.includes(p.error) ? ` (${p.error})` : ""}`, ...p });
  }
  for (const m of domProblems.items) {
    if (!storeProblems.some((p) => p.message === m)) finding({ check: "problems", ok: false, message: `[listed] ${m}` });
  }
  if (storeProblems.length === 0 && domProblems.items.length === 0 && domProblems.found) {
    finding({ check: "problems", ok: true, message: "Problems list is empty (\"No problems found\")" });
  }

  stage("panels");
  await page.evaluate(() => window.__ghvProbe.closeSidebar());
  await sleep(2500); // panels re-layout and redraw at their new size
  const settingsErrors = (await page.evaluate(() => window.__ghvProbe.settingsErrors())) ?? [];
  report.panel_settings_errors = settingsErrors;
  for (const e of settingsErrors) {
    finding({ check: "panel settings", ok: false, message: `${e.panelId}: ${e.path}: ${e.error}`, ...e });
  }
  if (settingsErrors.length === 0) finding({ check: "panel settings", ok: true, message: "no panel reports a settings or topic error" });

  const panelIds = Object.keys(layoutJson.configById ?? {});
  const typeOf = (id) => id.split("!")[0];
  report.panels = {};
  const geos = {};
  for (const id of panelIds) geos[id] = await panelGeometry(page, id);
  const full = await shot(page, "foxglove_full.png");
  await page.evaluate((b) => window.__ghvProbe.load("full", b), full);
  const count = (r, ex, mode, img = "full") => page.evaluate((n, rr, e, m) => window.__ghvProbe.count(n, rr, e, m), img, clipOf(r), ex, mode);
  const crop = async (name, r, img = "full") => {
    const b64 = await page.evaluate((n, rr) => window.__ghvProbe.crop(n, rr), img, clipOf(r));
    const file = path.join(outDir, name);
    fs.writeFileSync(file, Buffer.from(b64, "base64"));
    report.screenshots[name.replace(/\.png$/, "")] = file;
  };

  for (const id of panelIds) {
    const type = typeOf(id);
    const geo = geos[id];
    if (!geo) {
      if (["Plot", "3D", "map"].includes(type)) finding({ check: `panel ${id}`, ok: false, message: "panel not found in the page" });
      continue;
    }
    await crop(`foxglove_panel_${safeName(id)}.png`, geo.panel);
    const entry = { rect: geo.panel };
    report.panels[id] = entry;
    if (type === "Plot") {
      if (!geo.canvas) {
        finding({ check: `plot ${id}`, ok: false, message: "no chart canvas", text: geo.text });
        continue;
      }
      const chart = geo.canvas;
      entry.canvas = chart;
      const overlap = geo.legend.map((r) => intersect(r, chart)).filter(Boolean).reduce((a, r) => a + r.width * r.height, 0);
      const res = await count(chart, geo.legend.map(clipOf), "saturated");
      entry.curve_pixels = res.pixels;
      entry.legend_rows = geo.legend_rows;
      entry.legend_overlap_px = Math.round(overlap);
      finding({ check: `plot ${id}`, ok: res.pixels >= MIN_PLOT_PIXELS, message: `${res.pixels} curve pixels outside the legend (need ${MIN_PLOT_PIXELS})`, pixels: res.pixels });
      // The x labels: at most as wide as the widest label of this time range (the end, with
      // two decimals, e.g. "60.00"), or two have run into each other. The character width is
      // taken from the first label, the start "0.00" (Foxglove's monospace font at 10 px is 6 px
      // a character; a chart drawn before the web font loaded uses a wider fallback).
      const span = (after.end_s ?? snap.end_s) - (after.start_s ?? snap.start_s);
      const lab = await page.evaluate((rr) => window.__ghvProbe.xLabelRuns("full", rr), clipOf(chart));
      const first = lab.runs[0];
      const measured = first && first.x < chart.x + 0.25 * chart.width ? (first.width + 1) / 4 : undefined;
      const charPx = measured != undefined && measured >= 5 && measured <= 11 ? measured : LABEL_CHAR_PX;
      const widest = Math.ceil(charPx * Math.max(4, span.toFixed(2).length)) + 1;
      const wide = lab.runs.filter((r) => r.width > widest);
      entry.x_label_runs = lab.runs.map((r) => r.width);
      entry.x_label_char_px = Number(charPx.toFixed(2));
      finding({
        check: `plot labels ${id}`,
        ok: lab.runs.length >= 2 && wide.length === 0,
        message: lab.runs.length < 2
          ? `only ${lab.runs.length} x label(s) found`
          : wide.length === 0
            ? `${lab.runs.length} x labels, none overlapping (widest ${Math.max(...lab.runs.map((r) => r.width))} px, a label is at most ${widest} px at ${charPx.toFixed(1)} px a character)`
            : `x labels overlap: runs of ${wide.map((r) => r.width).join(", ")} px at x = ${wide.map((r) => r.x).join(", ")} (a label is at most ${widest} px at ${charPx.toFixed(1)} px a character)`,
      });
      const frac = overlap / (chart.width * chart.height);
      entry.legend_cut = geo.legend_cut;
      finding({
        check: `plot legend cut ${id}`,
        ok: geo.legend_cut === 0,
        message: geo.legend_cut === 0 ? `every legend row (${geo.legend_rows}) fits in the panel` : `${geo.legend_cut} of ${geo.legend_rows} legend rows are cut off by the panel's edge`,
      });
      finding({
        check: `plot legend ${id}`,
        ok: overlap < 1,
        message: overlap < 1 ? `legend (${geo.legend_rows} rows) is outside the plot area` : `legend (${geo.legend_rows} rows) covers ${Math.round(overlap)} px (${(100 * frac).toFixed(1)} %) of the plot area`,
        overlap_px: Math.round(overlap),
      });
    } else if (type === "map") {
      const area = geo.leaflet ? intersect(geo.leaflet, geo.panel) : undefined;
      if (!area) {
        finding({ check: `map ${id}`, ok: false, message: "no map in the panel", text: geo.text });
        continue;
      }
      const res = await count(area, geo.controls.map(clipOf), "saturated");
      entry.track_pixels = res.pixels;
      const need = opts.ws ? MIN_MAP_MARKER_PIXELS : MIN_MAP_PIXELS;
      const what = opts.ws ? "position-marker" : "track";
      finding({ check: `map ${id}`, ok: res.pixels >= need, message: `${res.pixels} ${what} pixels on the map (need ${need})`, pixels: res.pixels });
    } else if (type === "3D") {
      const view = geo.canvas;
      if (!view) {
        finding({ check: `3d ${id}`, ok: false, message: "no 3D canvas", text: geo.text });
        continue;
      }
      const nodes = await page.evaluate((pid) => window.__ghvProbe.settingsNodes(pid), id);
      entry.settings_nodes = nodes.filter((n) => /^(topics|transforms) > /.test(n.path)).map((n) => `${n.path}${n.visible === false ? " (hidden)" : ""}`);
      const colour = await count(view, [], "vehicle");
      // The same scene with the SceneUpdate topics hidden: what the vehicle adds.
      const cfg = await page.evaluate((pid) => window.__ghvProbe.panelConfig(pid), id);
      const sceneTopics = report.source.topics.filter((x) => x.schemaName === "foxglove.SceneUpdate").map((x) => x.name);
      const enabled = sceneTopics.filter((t) => cfg?.topics?.[t]?.visible === true);
      const offered = new Set(report.source.topics.map((x) => x.name));
      const missing = Object.keys(cfg?.topics ?? {}).filter((t) => cfg.topics[t]?.visible === true && !offered.has(t));
      entry.enabled_topics_not_in_source = missing;
      for (const t of missing) {
        finding({ check: `3d ${id}`, ok: false, message: `topic ${t} is enabled in the layout but the data source does not offer it (see Problems)`, topic: t });
      }
      let diff = { pixels: 0 };
      if (enabled.length > 0) {
        // Untick the topics' visibility in the panel's settings (its config is its own state
        // once mounted, so the layout is not edited behind its back), shoot, tick them again.
        const setVisible = (v) => page.evaluate((pid, ts, vv) => ts.every((t) => window.__ghvProbe.settingsUpdate(pid, ["topics", t, "visible"], vv, "boolean")), id, enabled, v);
        if (!(await setVisible(false))) throw new Error(`${id}: no settings handler to hide ${enabled.join(", ")}`);
        await sleep(2000);
        const without = await page.screenshot({ encoding: "base64" });
        await page.evaluate((b) => window.__ghvProbe.load("without", b), without);
        await crop(`foxglove_panel_${safeName(id)}_without_vehicle.png`, geo.panel, "without");
        diff = await page.evaluate((rr) => window.__ghvProbe.diff("full", "without", rr), clipOf(view));
        await setVisible(true);
        await sleep(1500);
      }
      entry.vehicle_pixels = colour.pixels;
      entry.vehicle_diff_pixels = diff.pixels;
      entry.scene_update_topics = enabled;
      const ok = colour.pixels >= MIN_VEHICLE_PIXELS && diff.pixels >= MIN_VEHICLE_DIFF_PIXELS;
      finding({
        check: `3d ${id}`,
        ok,
        message: enabled.length === 0
          ? `no foxglove.SceneUpdate topic (${sceneTopics.join(", ") || "none in the log"}) is enabled in the panel (vehicle-coloured pixels: ${colour.pixels})`
          : `vehicle: ${colour.pixels} vehicle-coloured pixels (need ${MIN_VEHICLE_PIXELS}), ${diff.pixels} pixels change when ${enabled.join(", ")} is hidden (need ${MIN_VEHICLE_DIFF_PIXELS})`,
        vehicle_pixels: colour.pixels,
        diff_pixels: diff.pixels,
      });
    }
  }

  stage("console");
  const layoutTopics = JSON.stringify(layoutJson).match(/"\/[A-Za-z0-9_/]+/g)?.map((t) => t.slice(1)) ?? [];
  const topicNames = [...new Set([...report.source.topics.map((t) => t.name), ...layoutTopics])].sort((a, b) => b.length - a.length);
  report.console_errors = consoleErrors;
  let bad = 0;
  for (const e of consoleErrors) {
    const topic = /topic (\/[^\s:,()]+)/.exec(e.text)?.[1] ?? topicNames.find((t) => new RegExp(`${t.replace(/[.*+?^${}()|[\]\\]/g, "\\$&")}(?![A-Za-z0-9_])`).test(e.text));
    const allowed = opts.allow.some((re) => re.test(e.text));
    if (!allowed) bad++;
    finding({ check: "console error", ok: allowed, message: `${topic ? `[${topic}] ` : ""}${e.text.slice(0, 500)}`, topic, stage: e.stage, allowed });
  }
  if (bad === 0) finding({ check: "console error", ok: true, message: `no console errors${consoleErrors.length ? ` (${consoleErrors.length} allowed)` : ""}` });
  report.viewer_lag = { warnings: viewerLag.length, max_s: viewerLag.length ? Number(Math.max(...viewerLag).toFixed(3)) : 0 };
  if (viewerLag.length) {
    finding({ check: "viewer lag", ok: true, message: `${viewerLag.length} "receiveTime very different" warnings of a viewer behind the flight by at most ${report.viewer_lag.max_s} s (under ${MAX_VIEWER_LAG_S} s: the browser catching up, not a clock mismatch)` });
  }
  report.external_requests = external;
  if (external.tiles) finding({ check: "network", ok: true, message: `${external.tiles} map tile requests answered with a blank tile (no network)` });
  for (const u of external.other) finding({ check: "network", ok: false, message: `unexpected request outside the test server: ${u}` });
}

try {
  await main();
  clearTimeout(watchdog);
  await finish(findings.some((f) => !f.ok) ? 1 : 0);
} catch (e) {
  finding({ check: "harness", ok: false, message: `${e.message} (stage "${report.stage}")` });
  await finish(3);
}
