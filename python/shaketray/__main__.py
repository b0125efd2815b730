"""python -m shaketray [STEPS]: the paper's default case for STEPS steps (default 1000),
printed as examples/c and examples/cpp print it."""

import sys

from shaketray import Simulation, version

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
sim = Simulation().set_area_fractions(0.30, 0.25, seed=1)
sim.step(steps)
print(f"shaketray {version()} (Python): {len(sim)} particles, {steps} steps, t = {sim.time:g} s")
print(f"phi_m40 = {sim.order_parameter(40)!r}")
print(f"hash = 0x{sim.state_hash:016x}")
