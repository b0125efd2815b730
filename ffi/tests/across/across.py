"""The Python end of the cross-process, cross-language snapshot test
(ffi/tests/snapshot_across.sh), through python/shaketray. Same arguments and output as
ffi/examples/snapshot_across.rs:

    python3 across.py run    2d|1d STEPS        uninterrupted run from the initial state
    python3 across.py write  2d|1d STEPS FILE   the same, then the snapshot into FILE
    python3 across.py resume FILE STEPS         restore FILE in a fresh system, step on

Each prints "hash = 0x..." (the state hash at the end).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "python"))

from shaketray import ShaketrayError, Simulation, default_params  # noqa: E402


def initial(dim):
    if dim == "2d":
        return Simulation().set_area_fractions(0.30, 0.25, seed=1)
    if dim == "1d":
        return Simulation(default_params(1)).set_block(8, 16)
    raise SystemExit(f"across (Python): give 2d or 1d, not {dim!r}")


def finish(sim, steps, file=None):
    sim.step(steps)
    if file is not None:
        Path(file).write_bytes(sim.snapshot())
    print(f"hash = 0x{sim.state_hash:016x}")
    sim.close()


def main(args):
    try:
        if len(args) == 3 and args[0] == "run":
            finish(initial(args[1]), int(args[2]))
        elif len(args) == 4 and args[0] == "write":
            finish(initial(args[1]), int(args[2]), args[3])
        elif len(args) == 3 and args[0] == "resume":
            finish(Simulation.from_snapshot(Path(args[1]).read_bytes()), int(args[2]))
        else:
            raise SystemExit(
                "usage: across.py run 2d|1d STEPS | write 2d|1d STEPS FILE | resume FILE STEPS"
            )
    except (ShaketrayError, OSError, ValueError) as e:
        raise SystemExit(f"across (Python): {e}")


if __name__ == "__main__":
    main(sys.argv[1:])
