// shaketray in JavaScript: a thin wrapper over the C ABI (include/shaketray.h) built for
// wasm32-unknown-unknown. Every shaketray_* call of the page, its worker and the node
// tests goes through this one module, with pointers into the module's memory.
//
// Works in a browser (window or worker) and in node: give `load` the wasm bytes, a
// Response, a URL or a compiled WebAssembly.Module.
//
// wasm32 types: size_t, uint32_t, int32_t and pointers are JS numbers; uint64_t is a
// BigInt; double is a number.

// Every struct starts with its size (include/shaketray.h, "Structs"): this wrapper passes
// the sizes of the structs it was written for, and the library reads and writes only those
// bytes (a newer library fills just these fields; an older one refuses a size it does not
// know with SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE).
//
// The fields of shaketray_params this page sets, as (type, byte offset) on wasm32. The
// defaults are read back through these offsets at load (a layout that moved fails there,
// loudly).
const PARAMS_FIELDS = {
  dimension: ["u32", 4],
  box_size: ["f64", 8],
  dt: ["f64", 16],
  stiffness: ["f64", 24],
  amplitude: ["f64", 32],
  frequency: ["f64", 40],
  mass_large: ["f64", 48],
  diameter_large: ["f64", 56],
  tray_friction_large: ["f64", 64],
  mass_small: ["f64", 72],
  diameter_small: ["f64", 80],
  tray_friction_small: ["f64", 88],
};
const PARAMS_SIZE = 176;

// shaketray_info and shaketray_profile on wasm32: their sizes and the fields read here.
const INFO_SIZE = 72;
const INFO_FIELDS = {
  dimension: ["u32", 4], ready: ["bool", 8], capacity: ["u64", 16], particles: ["u64", 24],
  large: ["u64", 32], small: ["u64", 40], step: ["u64", 48], time: ["f64", 56],
  meter_samples: ["u64", 64],
};
const PROFILE_SIZE = 80;
const PROFILE_FIELDS = {
  steps: ["u64", 8], step_seconds: ["f64", 16], neighbour_seconds: ["f64", 24],
  force_seconds: ["f64", 32], integration_seconds: ["f64", 40], meter_seconds: ["f64", 48],
  order_parameter_calls: ["u64", 56], order_parameter_seconds: ["f64", 64],
  placement_seconds: ["f64", 72],
};

// The defaults of shaketray_params_default(2, ...) (Table 1) that the check reads back.
const TABLE_1 = {
  dimension: 2, box_size: 40, dt: 1e-4, amplitude: 10, frequency: 2,
  mass_large: 1, diameter_large: 1, tray_friction_large: 1,
  mass_small: 0.025, diameter_small: 0.5, tray_friction_small: 1,
};

const PAGE = 65536;
const MESSAGE_BYTES = 512;

/** A failed call: `name` is the status name (SHAKETRAY_STATUS_...), `message` the library's. */
export class ShaketrayError extends Error {
  constructor(status, name, message) {
    super(`${name}: ${message}`);
    this.status = status;
    this.statusName = name;
    this.detail = message;
  }
}

/** Load the library: `source` is wasm bytes, a Response, a URL string or a Module. */
export async function load(source) {
  let module;
  if (source instanceof WebAssembly.Module) {
    module = source;
  } else if (typeof source === "string" || source instanceof URL) {
    const response = await fetch(source);
    if (!response.ok) throw new Error(`cannot load ${source}: HTTP ${response.status}`);
    module = await WebAssembly.compile(await response.arrayBuffer());
  } else if (typeof Response !== "undefined" && source instanceof Response) {
    module = await WebAssembly.compile(await source.arrayBuffer());
  } else {
    module = await WebAssembly.compile(source);
  }
  // The library imports nothing: no allocator shim, no clock, no JS glue.
  const instance = await WebAssembly.instantiate(module, {});
  return new Library(instance);
}

export class Library {
  constructor(instance) {
    this.fn = instance.exports;
    this.memory = instance.exports.memory;
    // Scratch memory of our own for out-parameters and buffers: pages this wrapper grows
    // itself, which the library's allocator never hands out (it uses only the pages it
    // grew). Grown again, never shrunk, when a buffer needs more.
    this.scratchBase = 0;
    this.scratchBytes = 0;
    this.scratch(4096);
    this.trapped = null;
    const p = this.defaultParams(2);
    for (const [field, value] of Object.entries(TABLE_1)) {
      if (p[field] !== value) {
        throw new Error(`web/shaketray.js reads ${field} = ${p[field]} from shaketray_params_default, expected ${value}: update PARAMS_FIELDS`);
      }
    }
    this.version = this.cString(this.fn.shaketray_version());
  }

  /** The address of `bytes` bytes of scratch memory (8-aligned); valid until the next call. */
  scratch(bytes) {
    if (bytes > this.scratchBytes) {
      const pages = Math.ceil(bytes / PAGE);
      const first = this.memory.grow(pages);
      this.scratchBase = first * PAGE;
      this.scratchBytes = pages * PAGE;
    }
    return this.scratchBase;
  }

  view() {
    return new DataView(this.memory.buffer);
  }

  cString(ptr) {
    const bytes = new Uint8Array(this.memory.buffer, ptr);
    const end = bytes.indexOf(0);
    return new TextDecoder().decode(bytes.subarray(0, end));
  }

  /** Call a shaketray_* function; a wasm trap (a bug in the library) poisons the instance. */
  call(name, ...args) {
    if (this.trapped) throw this.trapped;
    try {
      return this.fn[name](...args);
    } catch (e) {
      if (e instanceof WebAssembly.RuntimeError) {
        // On wasm32 a panic aborts (traps) instead of unwinding to the ABI's guard.
        this.trapped = new ShaketrayError(16, "SHAKETRAY_STATUS_PANIC", `${name} trapped (${e.message}); reload the library`);
        throw this.trapped;
      }
      throw e;
    }
  }

  /** Throw a ShaketrayError for a status other than OK, with the message recorded on `sys` (0: this thread's). */
  check(status, sys = 0) {
    if (status === 0) return;
    const buf = this.scratch(MESSAGE_BYTES);
    this.call("shaketray_last_error", sys, buf, MESSAGE_BYTES, 0);
    const message = this.cString(buf);
    const name = this.cString(this.call("shaketray_status_name", status));
    throw new ShaketrayError(status, name, message || this.cString(this.call("shaketray_status_message", status)));
  }

  /** shaketray_params_default(dimension) as a Params object. */
  defaultParams(dimension) {
    const ptr = this.scratch(PARAMS_SIZE);
    new Uint8Array(this.memory.buffer, ptr, PARAMS_SIZE).fill(0);
    this.view().setUint32(ptr, PARAMS_SIZE, true);
    this.check(this.call("shaketray_params_default", dimension, ptr));
    return new Params(new Uint8Array(this.memory.buffer, ptr, PARAMS_SIZE).slice());
  }

  /** Read a sized struct: zero `size` bytes, set the size field, call, decode `fields`. */
  readStruct(name, sys, size, fields) {
    const ptr = this.scratch(size);
    new Uint8Array(this.memory.buffer, ptr, size).fill(0);
    this.view().setUint32(ptr, size, true);
    this.check(this.call(name, sys, ptr), sys);
    const v = this.view();
    const out = {};
    for (const [field, [type, offset]] of Object.entries(fields)) {
      out[field] = type === "f64" ? v.getFloat64(ptr + offset, true)
        : type === "u64" ? v.getBigUint64(ptr + offset, true)
        : type === "bool" ? v.getUint8(ptr + offset) !== 0
        : v.getUint32(ptr + offset, true);
    }
    return out;
  }

  /** Particle counts {large, small} of area fractions in 2D. */
  countsForAreaFractions(params, rhoLarge, rhoSmall) {
    const ptr = this.scratch(params.bytes.length + 16);
    new Uint8Array(this.memory.buffer).set(params.bytes, ptr + 16);
    this.check(this.call("shaketray_counts_for_area_fractions", ptr + 16, rhoLarge, rhoSmall, ptr, ptr + 4));
    const v = this.view();
    return { large: v.getUint32(ptr, true), small: v.getUint32(ptr + 4, true) };
  }

  /** A new empty system (shaketray_new) with room for `capacity` particles. */
  create(params, capacity) {
    const ptr = this.scratch(params.bytes.length + 8);
    new Uint8Array(this.memory.buffer).set(params.bytes, ptr + 8);
    this.check(this.call("shaketray_new", ptr + 8, capacity, ptr));
    return new System(this, this.view().getUint32(ptr, true));
  }
}

/** A copy of a shaketray_params struct with named fields (PARAMS_FIELDS). */
export class Params {
  constructor(bytes) {
    this.bytes = bytes;
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    for (const [name, [type, offset]] of Object.entries(PARAMS_FIELDS)) {
      Object.defineProperty(this, name, {
        enumerable: true,
        get: () => (type === "f64" ? view.getFloat64(offset, true) : view.getUint32(offset, true)),
        set: (v) => (type === "f64" ? view.setFloat64(offset, v, true) : view.setUint32(offset, v, true)),
      });
    }
  }
}

/** A system handle. Reads and steps throw ShaketrayError with the library's message. */
export class System {
  constructor(lib, handle) {
    this.lib = lib;
    this.handle = handle;
  }

  run(name, ...args) {
    if (!this.handle) throw new Error("the system was freed");
    this.lib.check(this.lib.call(name, this.handle, ...args), this.handle);
  }

  /** Read one out-value: `type` "f64", "u64", "u32" or "size". */
  read(name, type, ...args) {
    const ptr = this.lib.scratch(8);
    this.run(name, ...args, ptr);
    const v = this.lib.view();
    if (type === "f64") return v.getFloat64(ptr, true);
    if (type === "u64") return v.getBigUint64(ptr, true);
    return v.getUint32(ptr, true);
  }

  setAreaFractions(rhoLarge, rhoSmall, seed) { this.run("shaketray_set_area_fractions", rhoLarge, rhoSmall, BigInt(seed)); }
  setBlock(nLarge, nSmall) { this.run("shaketray_set_block", nLarge, nSmall); }
  step(steps) { this.run("shaketray_step", BigInt(steps)); }

  /** shaketray_get_info: dimension, ready, capacity, particles, large, small, step, time, meter_samples (u64 as BigInt). */
  info() {
    if (!this.handle) throw new Error("the system was freed");
    return this.lib.readStruct("shaketray_get_info", this.handle, INFO_SIZE, INFO_FIELDS);
  }
  /** shaketray_get_profile: seconds per phase since the state was set (all 0 on wasm32, which has no clock; the counts are kept). */
  profile() {
    if (!this.handle) throw new Error("the system was freed");
    return this.lib.readStruct("shaketray_get_profile", this.handle, PROFILE_SIZE, PROFILE_FIELDS);
  }
  time() { return this.info().time; }
  stepCount() { return this.info().step; }
  particleCount() { return Number(this.info().particles); }
  orderParameter(m) { return this.read("shaketray_order_parameter", "f64", m); }
  largeSpacing() { return this.read("shaketray_large_spacing", "f64"); }
  stateHash() { return this.read("shaketray_state_hash", "u64"); }
  /** The state hash as the golden file writes it: 0x and 16 hex digits. */
  hashHex() { return "0x" + this.stateHash().toString(16).padStart(16, "0"); }

  /** Positions, cm, particle-major (x0, y0, x1, y1, ...), as a new Float64Array. */
  positions() {
    const lib = this.lib;
    const out = lib.scratch(8);
    this.run("shaketray_copy_positions", 0, 0, out);
    const len = lib.view().getUint32(out, true);
    const ptr = lib.scratch(8 + 8 * len);
    this.run("shaketray_copy_positions", ptr + 8, len, ptr);
    return new Float64Array(lib.memory.buffer, ptr + 8, len).slice();
  }

  /** Species codes (0 = L, 1 = S) as a new Uint8Array. */
  species() {
    const lib = this.lib;
    const out = lib.scratch(8);
    this.run("shaketray_copy_species", 0, 0, out);
    const len = lib.view().getUint32(out, true);
    const ptr = lib.scratch(8 + len);
    this.run("shaketray_copy_species", ptr + 8, len, ptr);
    return new Uint8Array(lib.memory.buffer, ptr + 8, len).slice();
  }

  free() {
    if (this.handle) this.lib.check(this.lib.call("shaketray_free", this.handle));
    this.handle = 0;
  }
}
