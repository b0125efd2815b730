// The simulation, off the page's thread: owns the library and the system, steps in chunks
// of "steps per frame" and posts each chunk's state. At most two frames are in flight:
// the page acknowledges each one when it has drawn it, so stepping keeps pace with the
// display without ever blocking it.
import { load, ShaketrayError } from "./shaketray.js";

let lib = null;
let sys = null;
let config = null;
let running = false;
let inFlight = 0;
let stepsPerFrame = 200;
let pauseAt = null; // a step count to stop at, or null
let step = 0n;
let generation = 0; // one per state set: acknowledgements of older frames are ignored

function report(error) {
  if (error instanceof ShaketrayError) {
    postMessage({ type: "error", name: error.statusName, message: error.detail });
  } else {
    postMessage({ type: "error", name: "Error", message: String(error && error.message || error) });
  }
}

// The state the page shows: one message per chunk (positions are transferred, not copied).
function frame(steps, stepMs, extra = {}) {
  const positions = sys.positions();
  const m = phiGrid(config.box_size, config.diameter_large);
  const message = {
    type: "frame",
    step: Number(step),
    time: sys.time(),
    phi: sys.orderParameter(m),
    m,
    hash: sys.hashHex(),
    positions,
    steps,
    stepMs,
    running,
    generation,
    ...extra,
  };
  postMessage(message, [positions.buffer]);
}

// Phi's grid: 1 cm cells of the paper's M = 40 at W = 40 (M = W / D_L, at most 64 cells a side).
export function phiGrid(w, dLarge) {
  return Math.max(1, Math.min(64, Math.round(w / dLarge)));
}

function setup(c) {
  const params = lib.defaultParams(2);
  params.box_size = c.box_size;
  params.tray_friction_large = c.tray_friction_large;
  params.tray_friction_small = c.tray_friction_small;
  const counts = lib.countsForAreaFractions(params, c.rho_large, c.rho_small);
  const next = lib.create(params, counts.large + counts.small);
  try {
    next.setAreaFractions(c.rho_large, c.rho_small, c.seed);
  } catch (e) {
    next.free();
    throw e;
  }
  // Only a state that was made replaces the running one.
  if (sys) sys.free();
  sys = next;
  config = { ...c, diameter_large: params.diameter_large, diameter_small: params.diameter_small };
  running = false;
  inFlight = 0;
  step = 0n;
  generation++;
  frame(0, 0, {
    reset: true,
    config: c,
    species: sys.species(),
    counts,
    w: params.box_size,
    diameterLarge: params.diameter_large,
    diameterSmall: params.diameter_small,
    dt: params.dt,
  });
}

// Step while running, up to two unacknowledged frames ahead of the page.
function pump() {
  while (running && inFlight < 2) {
    let n = BigInt(stepsPerFrame);
    if (pauseAt !== null) {
      const left = pauseAt - step;
      if (left <= 0n) {
        running = false;
        frame(0, 0, { pausedAt: Number(step) });
        return;
      }
      if (left < n) n = left;
    }
    const t0 = performance.now();
    try {
      sys.step(n);
    } catch (e) {
      running = false;
      report(e);
      frame(0, 0);
      return;
    }
    const stepMs = performance.now() - t0;
    step += n;
    const done = pauseAt !== null && step >= pauseAt;
    if (done) running = false;
    inFlight++;
    frame(Number(n), stepMs, { counted: true, ...(done ? { pausedAt: Number(step) } : {}) });
  }
}

onmessage = async (event) => {
  const m = event.data;
  try {
    switch (m.type) {
      case "init":
        lib = await load(new URL("./shaketray.wasm", import.meta.url));
        postMessage({ type: "ready", version: lib.version });
        break;
      case "setup":
        setup(m.config);
        break;
      case "settings":
        stepsPerFrame = m.stepsPerFrame;
        pauseAt = m.pauseAt === null ? null : BigInt(m.pauseAt);
        break;
      case "run":
        if (sys) {
          running = true;
          pump();
        }
        break;
      case "pause":
        if (running) {
          running = false;
          frame(0, 0);
        }
        break;
      case "ack":
        if (m.generation !== generation) break;
        inFlight--;
        pump();
        break;
    }
  } catch (e) {
    running = false;
    report(e);
  }
};
