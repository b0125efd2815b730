// wasm32 in the determinism matrix: the C ABI built for wasm32-unknown-unknown, run by
// node through the page's own wrapper (web/shaketray.js), must give every golden value of
// tests/golden/values.txt bit for bit.
//
//     node tests/web/golden.mjs target/wasm32-unknown-unknown/release/shaketray.wasm
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { load, ShaketrayError } from "../../web/shaketray.js";

const root = fileURLToPath(new URL("../..", import.meta.url));
const wasmPath = process.argv[2] ?? `${root}target/wasm32-unknown-unknown/release/shaketray.wasm`;

const golden = {};
for (const line of readFileSync(`${root}tests/golden/values.txt`, "utf8").split("\n")) {
  const m = line.match(/^(\S+) = (\S+)$/);
  if (m) golden[m[1]] = m[2];
}

let failures = 0;
function expect(key, got) {
  const want = golden[key];
  if (want === undefined) throw new Error(`no golden value ${key} in tests/golden/values.txt`);
  const ok = got === want;
  console.log(`${ok ? "ok  " : "FAIL"} ${key} = ${got}${ok ? "" : ` (golden ${want})`}`);
  if (!ok) failures++;
}
const bitsHex = (x) => {
  const v = new DataView(new ArrayBuffer(8));
  v.setFloat64(0, x);
  return "0x" + v.getBigUint64(0).toString(16).padStart(16, "0");
};

const lib = await load(readFileSync(wasmPath));
console.log(`shaketray ${lib.version} (wasm32) from ${wasmPath}`);

// 2D: the paper's default case, (0.30, 0.25) at W = 40 from seed 1.
const p2 = lib.defaultParams(2);
const counts = lib.countsForAreaFractions(p2, 0.3, 0.25);
const tray = lib.create(p2, counts.large + counts.small);
tray.setAreaFractions(0.3, 0.25, 1);
expect("paper_2d.placed.hash", tray.hashHex());
tray.step(1000);
expect("paper_2d.steps_1000.hash", tray.hashHex());
tray.step(9000);
expect("paper_2d.steps_10000.hash", tray.hashHex());
const phi = tray.orderParameter(40);
expect("paper_2d.steps_10000.phi_m40_bits", bitsHex(phi));
if (phi !== Number(golden["paper_2d.steps_10000.phi_m40"])) {
  console.log(`FAIL Phi = ${phi} differs from the golden decimal`);
  failures++;
}
// The sized structs through the wrapper: info and the profile (no clock on wasm32: the
// counts are kept, every time is 0).
const info = tray.info();
const profile = tray.profile();
const fine = info.step === 10000n && info.ready && info.dimension === 2 &&
  info.particles === BigInt(counts.large + counts.small) && info.large === BigInt(counts.large) &&
  profile.steps === 10000n && profile.order_parameter_calls === 1n && profile.step_seconds === 0;
console.log(`${fine ? "ok  " : "FAIL"} info and profile: step ${info.step}, ${info.particles} particles, profile ${profile.steps} steps, ${profile.step_seconds} s`);
if (!fine) failures++;
tray.free();

// 1D: the unmixed block, N_L = 8, N_S = 16 on W = 20.
const p1 = lib.defaultParams(1);
const line = lib.create(p1, 24);
line.setBlock(8, 16);
line.step(10000);
expect("line_1d.steps_10000.hash", line.hashHex());
expect("line_1d.steps_10000.large_spacing_bits", bitsHex(line.largeSpacing()));
line.free();

// A refused value comes back as the library's status and message.
const bad = lib.create(p2, 8192);
try {
  bad.setAreaFractions(0.6, 0.6, 1);
  console.log("FAIL (rho_L, rho_S) = (0.6, 0.6) was accepted");
  failures++;
} catch (e) {
  if (!(e instanceof ShaketrayError) || e.statusName !== "SHAKETRAY_STATUS_INVALID_ARGUMENT" || !e.detail.includes("1.2")) {
    console.log(`FAIL (0.6, 0.6) gave ${e}`);
    failures++;
  } else {
    console.log(`ok   (0.6, 0.6) refused: ${e.message}`);
  }
}
bad.free();

if (failures) {
  console.log(`wasm32 golden values: ${failures} failed`);
  process.exit(1);
}
console.log("wasm32 golden values: all bit-identical");
