// The page: controls, the tray and the Phi(t) plot. The simulation runs in worker.js; this
// thread only draws the frames it posts and acknowledges each one once drawn.

const GREY = "rgb(150, 150, 150)"; // L particles, as in `shaketray run`'s snapshots
const BLACK = "rgb(0, 0, 0)"; // S particles

// Opening preset: a quarter of the paper's particles (W = 20), about real time here.
const PRESETS = {
  quarter: { box_size: 20, rho_large: 0.3, rho_small: 0.25, tray_friction_large: 1, tray_friction_small: 1, seed: "1" },
  paper: { box_size: 40, rho_large: 0.3, rho_small: 0.25, tray_friction_large: 1, tray_friction_small: 1, seed: "1" },
};
// The four steady states of the paper's Fig. 1, on the tray size in the form.
const FIG1 = {
  a: [0.1, 0.65], // no stripes
  b: [0.3, 0.55], // stripes perpendicular to the oscillation
  c: [0.3, 0.25], // stripes parallel to it
  d: [0.4, 0.4], // crossed stripes
};

const $ = (id) => document.getElementById(id);
const form = $("controls");
const trayCanvas = $("tray");
const phiCanvas = $("phi");

const worker = new Worker(new URL("./worker.js", import.meta.url), { type: "module" });

let tray = null; // { w, dLarge, dSmall, species, counts, dt, config }
let latest = null; // the newest frame not drawn yet
let unacked = []; // generations of counted frames received, not acknowledged yet
let drawScheduled = false;
let running = false;
let phiSeries = []; // [t, phi]
let rate = []; // [wall ms, steps, step ms] of recent frames

// ---------------------------------------------------------------------------------------
// Messages from the worker.

worker.onmessage = (event) => {
  const m = event.data;
  if (m.type === "ready") {
    $("version").textContent = `shaketray ${m.version}, wasm32`;
    document.body.dataset.state = "ready";
    applyPreset("quarter");
    return;
  }
  if (m.type === "error") {
    showError(`${m.name}: ${m.message}`);
    if (!running) $("rate").textContent = "paused";
    return;
  }
  if (m.type !== "frame") return;
  if (m.reset) {
    tray = {
      w: m.w, dLarge: m.diameterLarge, dSmall: m.diameterSmall, dt: m.dt,
      species: m.species, counts: m.counts, config: m.config, generation: m.generation,
    };
    phiSeries = [];
    rate = [];
    unacked = [];
    $("particles").textContent = `${m.counts.large + m.counts.small} (${m.counts.large} L + ${m.counts.small} S)`;
    $("phi-label").textContent = `Phi (M = ${m.m})`;
    hideError();
    if (autoplay) {
      autoplay = false;
      play();
    }
  }
  if (!tray || m.generation !== tray.generation) return;
  if (m.counted) unacked.push(m.generation);
  if (m.steps > 0) rate.push([performance.now(), m.steps, m.stepMs]);
  phiSeries.push([m.time, m.phi]);
  if (!m.running) setRunning(false);
  latest = m;
  if (!drawScheduled) {
    drawScheduled = true;
    requestAnimationFrame(drawLatest);
  }
};

function drawLatest() {
  drawScheduled = false;
  const m = latest;
  if (!m) return;
  drawTray(m.positions, m.time);
  drawPhi();
  showReadout(m);
  for (const generation of unacked) worker.postMessage({ type: "ack", generation });
  unacked = [];
}

// ---------------------------------------------------------------------------------------
// Controls.

let autoplay = new URLSearchParams(location.search).get("play") !== "0";

function readConfig() {
  const num = (name) => Number(form.elements[name].value);
  const seedText = form.elements.seed.value.trim();
  if (!/^\d+$/.test(seedText) || BigInt(seedText) >= 2n ** 64n) {
    throw new Error(`seed = "${seedText}" must be a whole number from 0 to 2^64 - 1`);
  }
  return {
    box_size: num("box_size"),
    rho_large: num("rho_large"),
    rho_small: num("rho_small"),
    tray_friction_large: num("tray_friction_large"),
    tray_friction_small: num("tray_friction_small"),
    seed: seedText,
  };
}

function reset() {
  let config;
  try {
    config = readConfig();
  } catch (e) {
    showError(e.message);
    return;
  }
  pause();
  // The random placement takes up to about a second for the densest states.
  $("rate").textContent = "placing the particles…";
  $("rate-detail").textContent = "";
  worker.postMessage({ type: "setup", config: { ...config, seed: BigInt(config.seed) } });
}

function applyPreset(name) {
  for (const [k, v] of Object.entries(PRESETS[name])) form.elements[k].value = v;
  reset();
}

function sendSettings() {
  const pauseText = form.elements.pause_at.value.trim();
  worker.postMessage({
    type: "settings",
    stepsPerFrame: Number(form.elements.steps_per_frame.value),
    pauseAt: pauseText === "" ? null : Math.max(0, Math.floor(Number(pauseText))),
  });
}

function play() {
  if (!tray) return;
  sendSettings();
  setRunning(true);
  worker.postMessage({ type: "run" });
}

function pause() {
  if (running) worker.postMessage({ type: "pause" });
  setRunning(false);
}

function setRunning(on) {
  running = on;
  $("play").textContent = on ? "Pause" : "Play";
  document.body.dataset.running = on ? "yes" : "no";
}

form.addEventListener("submit", (e) => {
  e.preventDefault();
  reset();
});
$("play").addEventListener("click", () => (running ? pause() : play()));
form.elements.steps_per_frame.addEventListener("change", sendSettings);
form.elements.pause_at.addEventListener("change", sendSettings);
for (const button of document.querySelectorAll("[data-preset]")) {
  button.addEventListener("click", () => applyPreset(button.dataset.preset));
}
for (const button of document.querySelectorAll("[data-fig1]")) {
  button.addEventListener("click", () => {
    const [l, s] = FIG1[button.dataset.fig1];
    form.elements.rho_large.value = l;
    form.elements.rho_small.value = s;
    reset();
  });
}

function showError(text) {
  const box = $("error");
  box.textContent = text;
  box.hidden = false;
}

function hideError() {
  $("error").hidden = true;
  $("error").textContent = "";
}

// ---------------------------------------------------------------------------------------
// Readouts.

function showReadout(m) {
  $("time").textContent = `${m.time.toFixed(3)} s`;
  $("step").textContent = String(m.step);
  document.body.dataset.step = String(m.step);
  $("hash").textContent = m.hash;
  // Shortest decimal that reads back to the same double: what the golden file compares.
  $("phi-value").textContent = String(m.phi);
  // Steps per second over the last two seconds of frames.
  const now = performance.now();
  rate = rate.filter(([t]) => now - t < 2000);
  if (running && rate.length > 1) {
    const span = (now - rate[0][0]) / 1000;
    const steps = rate.slice(1).reduce((a, [, n]) => a + n, 0);
    const stepping = rate.reduce((a, [, n, ms]) => [a[0] + n, a[1] + ms], [0, 0]);
    const perSecond = steps / span;
    const n = tray.counts.large + tray.counts.small;
    const ns = (1e6 * stepping[1]) / (stepping[0] * n);
    $("rate").textContent = `${Math.round(perSecond).toLocaleString("en")} steps/s`;
    $("rate-detail").textContent = `${(perSecond * tray.dt).toFixed(2)}x real time; ${ns.toFixed(0)} ns per particle-step in shaketray_step`;
    document.body.dataset.stepsPerSecond = String(perSecond);
  } else if (!running) {
    $("rate").textContent = "paused";
  }
}

// ---------------------------------------------------------------------------------------
// The tray: L grey under S black, to scale, periodic copies at the edges, the
// oscillation arrow and a scale bar beneath (as cli/src/plot.rs draws snapshots).

function fitCanvas(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
    canvas.width = Math.round(w * ratio);
    canvas.height = Math.round(h * ratio);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  return [ctx, w, h];
}

// The paper's 20 cm bar on its 40 cm tray; half the tray (a round number) elsewhere.
function scaleBarLength(w) {
  if (w >= 30) return 20;
  const half = w / 2;
  const p = 10 ** Math.floor(Math.log10(half));
  return Math.floor(half / p) * p;
}

function drawTray(positions, time) {
  const [ctx, aw, ah] = fitCanvas(trayCanvas);
  const { w, dLarge, dSmall, species } = tray;
  ctx.fillStyle = "white";
  ctx.fillRect(0, 0, aw, ah);
  const titleH = 30;
  const footH = 52;
  const margin = 12;
  const side = Math.min(aw - 2 * margin, ah - titleH - footH);
  const x0 = (aw - side) / 2;
  const y0 = titleH;
  const px = side / w;

  ctx.save();
  ctx.beginPath();
  ctx.rect(x0, y0, side, side);
  ctx.clip();
  // L under S so that small particles in the gaps stay visible.
  for (const [code, d, colour] of [[0, dLarge, GREY], [1, dSmall, BLACK]]) {
    const r = Math.max((d / 2) * px, 0.75);
    ctx.beginPath();
    for (let i = 0; i < species.length; i++) {
      if (species[i] !== code) continue;
      const x = positions[2 * i];
      const y = positions[2 * i + 1];
      const xs = x < d / 2 ? [x, x + w] : x > w - d / 2 ? [x, x - w] : [x];
      const ys = y < d / 2 ? [y, y + w] : y > w - d / 2 ? [y, y - w] : [y];
      for (const cx of xs) {
        for (const cy of ys) {
          const sx = x0 + cx * px;
          const sy = y0 + side - cy * px; // y up, as in a plot
          ctx.moveTo(sx + r, sy);
          ctx.arc(sx, sy, r, 0, 2 * Math.PI);
        }
      }
    }
    ctx.fillStyle = colour;
    ctx.fill();
  }
  ctx.restore();
  ctx.strokeStyle = BLACK;
  ctx.lineWidth = 1;
  ctx.strokeRect(x0 + 0.5, y0 + 0.5, side - 1, side - 1);

  ctx.fillStyle = BLACK;
  ctx.font = "16px system-ui, sans-serif";
  ctx.textAlign = "center";
  ctx.textBaseline = "middle";
  const c = tray.config;
  ctx.fillText(`t = ${time.toFixed(2)} s   (ρL, ρS) = (${c.rho_large}, ${c.rho_small}), W = ${w} cm`, aw / 2, titleH / 2);

  // Footer: the oscillation direction (along x) and a scale bar.
  const fy = y0 + side + 20;
  const ax0 = x0 + 4;
  const ax1 = x0 + 60;
  ctx.lineWidth = 2;
  ctx.beginPath();
  ctx.moveTo(ax0, fy);
  ctx.lineTo(ax1, fy);
  for (const [tip, dir] of [[ax0, 1], [ax1, -1]]) {
    ctx.moveTo(tip + 8 * dir, fy - 5);
    ctx.lineTo(tip, fy);
    ctx.lineTo(tip + 8 * dir, fy + 5);
  }
  ctx.stroke();
  ctx.font = "14px system-ui, sans-serif";
  ctx.textAlign = "left";
  ctx.textBaseline = "top";
  ctx.fillText("oscillation", ax0, fy + 8);
  const barCm = scaleBarLength(w);
  const barPx = barCm * px;
  const bx1 = x0 + side;
  ctx.lineWidth = 4;
  ctx.beginPath();
  ctx.moveTo(bx1 - barPx, fy);
  ctx.lineTo(bx1, fy);
  ctx.stroke();
  ctx.textAlign = "center";
  ctx.fillText(`${barCm} cm`, bx1 - barPx / 2, fy + 6);
}

// ---------------------------------------------------------------------------------------
// Phi(t): -1 (stripes perpendicular to the oscillation) .. +1 (parallel), t from 0.

function drawPhi() {
  const [ctx, aw, ah] = fitCanvas(phiCanvas);
  ctx.fillStyle = "white";
  ctx.fillRect(0, 0, aw, ah);
  const left = 44;
  const right = 12;
  const top = 10;
  const bottom = 30;
  const pw = aw - left - right;
  const ph = ah - top - bottom;
  const tEnd = phiSeries.length ? phiSeries[phiSeries.length - 1][0] : 0;
  const tMax = Math.max(1, niceCeil(tEnd));
  const X = (t) => left + (t / tMax) * pw;
  const Y = (v) => top + ((1 - v) / 2) * ph;

  ctx.strokeStyle = "rgb(225, 225, 225)";
  ctx.lineWidth = 1;
  ctx.fillStyle = BLACK;
  ctx.font = "12px system-ui, sans-serif";
  ctx.textAlign = "right";
  ctx.textBaseline = "middle";
  for (const v of [-1, -0.5, 0, 0.5, 1]) {
    ctx.beginPath();
    ctx.moveTo(left, Y(v));
    ctx.lineTo(left + pw, Y(v));
    ctx.stroke();
    ctx.fillText(String(v), left - 6, Y(v));
  }
  ctx.textAlign = "center";
  ctx.textBaseline = "top";
  const ticks = 5;
  for (let k = 0; k <= ticks; k++) {
    const t = (tMax * k) / ticks;
    ctx.fillText(String(+t.toFixed(2)), X(t), top + ph + 4);
  }
  ctx.fillText("t (s)", left + pw / 2, top + ph + 16);
  ctx.strokeStyle = BLACK;
  ctx.strokeRect(left + 0.5, top + 0.5, pw - 1, ph - 1);

  if (phiSeries.length > 1) {
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    // At most one point a pixel column.
    const stride = Math.max(1, Math.floor(phiSeries.length / pw));
    for (let i = 0; i < phiSeries.length; i += stride) {
      const [t, v] = phiSeries[i];
      if (i === 0) ctx.moveTo(X(t), Y(v));
      else ctx.lineTo(X(t), Y(v));
    }
    const [t, v] = phiSeries[phiSeries.length - 1];
    ctx.lineTo(X(t), Y(v));
    ctx.stroke();
  }
}

function niceCeil(t) {
  if (t <= 0) return 0;
  const p = 10 ** Math.floor(Math.log10(t));
  for (const m of [1, 2, 5, 10]) if (m * p >= t) return m * p;
  return 10 * p;
}

worker.postMessage({ type: "init" });
