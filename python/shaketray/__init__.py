"""shaketray from Python: a ctypes binding of the C ABI (include/shaketray.h).

    from shaketray import Simulation

    sim = Simulation().set_area_fractions(0.30, 0.25, seed=1)   # the paper's default case
    sim.step(1000)
    print(sim.time, sim.order_parameter(40), hex(sim.state_hash))
    x = sim.positions          # numpy array (N, 2), cm
    v = sim.velocities         # numpy array (N, 2), cm/s

As the C ABI, a system is made one way: Simulation(params, capacity) makes an empty one,
and one of set_area_fractions / set_random / set_block / set_state / restore gives it a
state (each returns the Simulation, so the calls chain). Simulation.from_snapshot is the
one shortcut: it reads the dimension and particle count from the snapshot's header.

Every failure raises ShaketrayError carrying the library's status and detailed message.

The shared library is looked for, in order: the path in the environment variable
SHAKETRAY_LIB (a file, or a folder holding libshaketray.so); inside this package, where
`pip install ./python` puts the one it builds (libshaketray<EXT_SUFFIX>, or libshaketray.so);
and, in a checkout of the repository, its cargo target folder ($CARGO_TARGET_DIR, else
target/), release before debug, as `cargo build --release -p shaketray-ffi` builds it.

Threads: ctypes releases the GIL during each call, so distinct Simulation objects may step
on different threads at once; one Simulation must not be used by two threads at once.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
import struct
import sys
from ctypes import (
    POINTER,
    Structure,
    byref,
    c_bool,
    c_char,
    c_char_p,
    c_double,
    c_int32,
    c_size_t,
    c_uint8,
    c_uint32,
    c_uint64,
    c_void_p,
)
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, Optional, Tuple, TypeVar

import numpy as np
import numpy.typing as npt

__all__ = [
    "Simulation",
    "ShaketrayError",
    "Params",
    "SpeciesParams",
    "default_params",
    "counts_for_area_fractions",
    "version",
    "library_path",
    "LARGE",
    "SMALL",
]

#: Species codes.
LARGE = 0
SMALL = 1

_STATUS_NAMES = [
    "OK",
    "NULL_POINTER",
    "INVALID_ARGUMENT",
    "INVALID_PARAMS",
    "WRONG_DIMENSION",
    "CAPACITY_EXCEEDED",
    "BUFFER_TOO_SMALL",
    "PLACEMENT_FAILED",
    "NOT_READY",
    "SIMULATION_FAILED",
    "NO_VALUE",
    "SNAPSHOT_TRUNCATED",
    "SNAPSHOT_CORRUPT",
    "SNAPSHOT_INCOMPATIBLE",
    "BAD_HANDLE",
    "OUT_OF_MEMORY",
    "PANIC",
    "UNKNOWN_STRUCT_SIZE",
]
#: Status codes by name, e.g. STATUS["INVALID_PARAMS"] == 3.
STATUS = {name: code for code, name in enumerate(_STATUS_NAMES)}


class ShaketrayError(Exception):
    """A failed library call. `status` is the code, `status_name` its name (e.g.
    "SHAKETRAY_STATUS_INVALID_PARAMS"), `detail` the library's detailed message."""

    def __init__(self, status: int, detail: str) -> None:
        self.status = status
        self.status_name = _lib.shaketray_status_name(status).decode()
        self.detail = detail
        super().__init__(f"{self.status_name}: {detail}")


class SpeciesParams(Structure):
    """Properties of one species: mass (g), diameter (cm), tray_friction (g/s)."""

    _fields_ = [("mass", c_double), ("diameter", c_double), ("tray_friction", c_double)]


class _Sized(Structure):
    """A struct that starts with its size (include/shaketray.h, "Structs"): made with
    size = sizeof this module's struct, which the library reads and writes, no more."""

    def __init__(self, **fields: Any) -> None:
        super().__init__(size=ctypes.sizeof(type(self)), **fields)


class Params(_Sized):
    """shaketray_params (see include/shaketray.h for every field's meaning and unit).
    Make one with default_params() and change fields; species[0] is L, species[1] is S."""

    _fields_ = [
        ("size", c_uint32),
        ("dimension", c_uint32),
        ("box_size", c_double),
        ("dt", c_double),
        ("stiffness", c_double),
        ("amplitude", c_double),
        ("frequency", c_double),
        ("species", SpeciesParams * 2),
        ("restitution", (c_double * 2) * 2),
        ("meter_start", c_double),
        ("meter_end", c_double),
        ("neighbour_skin", c_double),
        ("overlap_limit", c_double),
        ("placement_tolerance", c_double),
        ("placement_max_iterations", c_uint32),
    ]

    def copy(self) -> Params:
        other = Params()
        ctypes.memmove(byref(other), byref(self), ctypes.sizeof(Params))
        return other


class _Counters(_Sized):
    _fields_ = [
        ("size", c_uint32),
        ("contacts", c_uint64),
        ("listed_pairs", c_uint64),
        ("neighbour_builds", c_uint64),
        ("neighbour_fallbacks", c_uint64),
        ("deepest_overlap", c_double),
        ("deepest_overlap_seen", c_double),
        ("placement_iterations", c_uint64),
        ("placement_max_overlap", c_double),
    ]


class _Info(_Sized):
    _fields_ = [
        ("size", c_uint32),
        ("dimension", c_uint32),
        ("ready", c_bool),
        ("capacity", c_uint64),
        ("particles", c_uint64),
        ("large", c_uint64),
        ("small", c_uint64),
        ("step", c_uint64),
        ("time", c_double),
        ("meter_samples", c_uint64),
    ]


class _Profile(_Sized):
    _fields_ = [
        ("size", c_uint32),
        ("steps", c_uint64),
        ("step_seconds", c_double),
        ("neighbour_seconds", c_double),
        ("force_seconds", c_double),
        ("integration_seconds", c_double),
        ("meter_seconds", c_double),
        ("order_parameter_calls", c_uint64),
        ("order_parameter_seconds", c_double),
        ("placement_seconds", c_double),
    ]


def _as_dict(struct: Structure) -> Dict[str, Any]:
    names = (field[0] for field in struct._fields_)
    return {name: getattr(struct, name) for name in names if name != "size"}


_LIBRARY_NAMES = {"darwin": "libshaketray.dylib", "win32": "shaketray.dll"}


def _candidates() -> Iterator[Path]:
    name = _LIBRARY_NAMES.get(sys.platform, "libshaketray.so")
    here = Path(__file__).resolve().parent
    # Bundled by pip: setuptools-rust names it like an extension module.
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        yield here / f"libshaketray{suffix}"
    yield here / name
    checkout = here.parent.parent
    if (checkout / "ffi" / "Cargo.toml").is_file():
        target = Path(os.environ.get("CARGO_TARGET_DIR") or checkout / "target")
        yield target / "release" / name
        yield target / "debug" / name


def _find_library() -> Path:
    explicit = os.environ.get("SHAKETRAY_LIB")
    if explicit:
        path = Path(explicit)
        if path.is_dir():
            path = path / _LIBRARY_NAMES.get(sys.platform, "libshaketray.so")
        if not path.is_file():
            raise ImportError(f"SHAKETRAY_LIB = {explicit!r}: no shaketray library there")
        return path
    tried = list(_candidates())
    for path in tried:
        if path.is_file():
            return path
    raise ImportError(
        "libshaketray not found (pip install ./python, or cargo build --release -p "
        "shaketray-ffi in a checkout, or set SHAKETRAY_LIB); looked in: "
        + ", ".join(map(str, dict.fromkeys(map(str, tried))))
    )


def _load() -> Tuple[ctypes.CDLL, Path]:
    path = _find_library()
    lib = ctypes.CDLL(str(path))
    S, P = c_int32, POINTER
    sys_p = c_void_p
    signatures = {
        "shaketray_version": (c_char_p, []),
        "shaketray_status_message": (c_char_p, [c_int32]),
        "shaketray_status_name": (c_char_p, [c_int32]),
        "shaketray_last_error": (S, [sys_p, P(c_char), c_size_t, P(c_size_t)]),
        "shaketray_params_default": (S, [c_uint32, P(Params)]),
        "shaketray_params_validate": (S, [P(Params)]),
        "shaketray_counts_for_area_fractions": (
            S,
            [P(Params), c_double, c_double, P(c_size_t), P(c_size_t)],
        ),
        "shaketray_system_size": (S, [c_uint32, c_size_t, P(c_size_t), P(c_size_t)]),
        "shaketray_new": (S, [P(Params), c_size_t, P(sys_p)]),
        "shaketray_free": (S, [sys_p]),
        "shaketray_set_area_fractions": (S, [sys_p, c_double, c_double, c_uint64]),
        "shaketray_set_random": (S, [sys_p, c_size_t, c_size_t, c_uint64]),
        "shaketray_set_block": (S, [sys_p, c_size_t, c_size_t]),
        "shaketray_set_explicit": (
            S,
            [sys_p, c_size_t, P(c_uint8), P(c_double), P(c_double), c_uint64],
        ),
        "shaketray_step": (S, [sys_p, c_uint64]),
        "shaketray_get_info": (S, [sys_p, P(_Info)]),
        "shaketray_get_params": (S, [sys_p, P(Params)]),
        "shaketray_get_counters": (S, [sys_p, P(_Counters)]),
        "shaketray_get_profile": (S, [sys_p, P(_Profile)]),
        "shaketray_copy_positions": (S, [sys_p, P(c_double), c_size_t, P(c_size_t)]),
        "shaketray_copy_velocities": (S, [sys_p, P(c_double), c_size_t, P(c_size_t)]),
        "shaketray_copy_species": (S, [sys_p, P(c_uint8), c_size_t, P(c_size_t)]),
        "shaketray_order_parameter": (S, [sys_p, c_uint32, P(c_double)]),
        "shaketray_large_spacing": (S, [sys_p, P(c_double)]),
        "shaketray_mean_large_spacing": (S, [sys_p, P(c_double)]),
        "shaketray_msd": (S, [sys_p, P(c_double)]),
        "shaketray_state_hash": (S, [sys_p, P(c_uint64)]),
        "shaketray_snapshot_write": (S, [sys_p, P(c_uint8), c_size_t, P(c_size_t)]),
        "shaketray_snapshot_restore": (S, [sys_p, P(c_uint8), c_size_t]),
        "shaketray_meter_write": (S, [sys_p, P(c_uint8), c_size_t, P(c_size_t)]),
        "shaketray_meter_restore": (S, [sys_p, P(c_uint8), c_size_t]),
    }
    for name, (restype, argtypes) in signatures.items():
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
    return lib, path


_lib, _path = _load()


def library_path() -> Path:
    """The path of the shared library in use."""
    return _path


def version() -> str:
    """The library's version string."""
    return str(_lib.shaketray_version().decode())


def _message(handle: Optional[c_void_p]) -> str:
    needed = c_size_t(0)
    _lib.shaketray_last_error(handle, None, 0, byref(needed))
    buf = ctypes.create_string_buffer(needed.value + 1)
    _lib.shaketray_last_error(handle, buf, len(buf), None)
    return buf.value.decode("utf-8", "replace")


def _check(status: int, handle: Optional[c_void_p] = None) -> None:
    if status != 0:
        raise ShaketrayError(status, _message(handle))


def default_params(dimension: int = 2, **fields: Any) -> Params:
    """The paper's parameters (Table 1) for dimension 2 (W = 40 cm) or 1 (W = 20 cm), with
    any top-level field overridden by keyword, e.g. default_params(2, box_size=20.0)."""
    p = Params()
    _check(_lib.shaketray_params_default(dimension, byref(p)))
    for name, value in fields.items():
        if name not in {field[0] for field in Params._fields_}:
            raise TypeError(f"shaketray_params has no field {name!r}")
        setattr(p, name, value)
    return p


def counts_for_area_fractions(
    rho_l: float, rho_s: float, params: Optional[Params] = None
) -> Tuple[int, int]:
    """(N_L, N_S) of area fractions (rho_L, rho_S) in 2D (611 and 2037 for the paper's
    default (0.30, 0.25) at W = 40), under `params` (default: default_params(2))."""
    p = default_params(2) if params is None else params
    n_l, n_s = c_size_t(), c_size_t()
    _check(_lib.shaketray_counts_for_area_fractions(byref(p), rho_l, rho_s, byref(n_l), byref(n_s)))
    return n_l.value, n_s.value


def _f64_array(values: npt.ArrayLike, count: int, name: str) -> npt.NDArray[np.float64]:
    a = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    if a.size != count:
        raise ValueError(f"{name} has {a.size} values, {count} expected")
    return a


_S = TypeVar("_S", bound="Simulation")


class Simulation:
    """One simulated system (a handle of the C library), made empty: give it a state with
    set_area_fractions(), set_random(), set_block(), set_state() or restore(), each of
    which returns the Simulation:

        sim = Simulation().set_area_fractions(0.30, 0.25, seed=1)

    `params` (a Params, default: default_params(dimension)) sets the model; `dimension`
    is used only when params is not given. `capacity` is the number of particles it must
    hold, rounded up to the library's tier (at least 8192 in 2D and 4096 in 1D).
    """

    def __init__(
        self, params: Optional[Params] = None, capacity: int = 0, *, dimension: int = 2
    ) -> None:
        self._handle: Optional[c_void_p] = None
        if params is None:
            params = default_params(dimension)
        self._params_in = params.copy()
        handle = c_void_p()
        _check(_lib.shaketray_new(byref(self._params_in), capacity, byref(handle)))
        self._handle = handle

    @classmethod
    def from_snapshot(cls: type[_S], data: bytes, params: Optional[Params] = None) -> _S:
        """A new system restored from snapshot bytes, its dimension and particle count
        read from the snapshot's header (`params` supplies the meter window): the one
        shortcut, as the caller would otherwise parse the header."""
        data = bytes(data)
        if len(data) < 32:
            raise ShaketrayError(STATUS["SNAPSHOT_TRUNCATED"], "snapshot is truncated")
        dimension, = struct.unpack_from("<I", data, 12)
        count, = struct.unpack_from("<Q", data, 24)
        if params is None and dimension in (1, 2):
            params = default_params(dimension)
        return cls(params, min(count, 2**62), dimension=dimension).restore(data)

    # -- lifetime -------------------------------------------------------------------------

    def close(self) -> None:
        """Release the system now (also done when the object is collected)."""
        if self._handle is not None:
            _lib.shaketray_free(self._handle)
            self._handle = None

    def __enter__(self: _S) -> _S:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    def _live(self) -> c_void_p:
        if self._handle is None:
            raise ValueError("this Simulation was closed")
        return self._handle

    def _call(self, fn: Callable[..., int], *args: Any) -> None:
        handle = self._live()
        _check(fn(handle, *args), handle)

    def _get(self, fn: Callable[..., int], ctype: Any) -> Any:
        out = ctype()
        self._call(fn, byref(out))
        return out.value

    def _info(self) -> _Info:
        info = _Info()
        self._call(_lib.shaketray_get_info, byref(info))
        return info

    # -- state ----------------------------------------------------------------------------

    def set_area_fractions(self: _S, rho_l: float, rho_s: float, seed: int = 1) -> _S:
        """Replace the state by the random 2D state of area fractions (rho_L, rho_S)."""
        self._call(_lib.shaketray_set_area_fractions, c_double(rho_l), c_double(rho_s), seed)
        return self

    def set_random(self: _S, n_large: int, n_small: int, seed: int = 1) -> _S:
        """Replace the state by a random state of N_L and N_S particles (1D or 2D)."""
        self._call(_lib.shaketray_set_random, n_large, n_small, seed)
        return self

    def set_block(self: _S, n_large: int, n_small: int) -> _S:
        """Replace the state by the 1D unmixed block state of N_L and N_S particles."""
        self._call(_lib.shaketray_set_block, n_large, n_small)
        return self

    def set_state(
        self: _S,
        species: npt.ArrayLike,
        positions: npt.ArrayLike,
        velocities: npt.ArrayLike,
        step: int = 0,
    ) -> _S:
        """Replace the state by an explicit one (copied): N species codes, N x D positions
        (cm) and N x D velocities (cm/s), at step `step`."""
        codes = np.ascontiguousarray(species, dtype=np.uint8).reshape(-1)
        n = codes.size
        d = self.dimension
        x = _f64_array(positions, n * d, "positions")
        v = _f64_array(velocities, n * d, "velocities")
        self._call(
            _lib.shaketray_set_explicit,
            n,
            codes.ctypes.data_as(POINTER(c_uint8)),
            x.ctypes.data_as(POINTER(c_double)),
            v.ctypes.data_as(POINTER(c_double)),
            step,
        )
        return self

    def step(self, steps: int = 1) -> None:
        """Advance `steps` time steps."""
        if steps < 0:
            raise ValueError("steps must not be negative")
        self._call(_lib.shaketray_step, steps)

    @property
    def info(self) -> Dict[str, Any]:
        """What the system is and where it stands (shaketray_info), as a dict: dimension,
        ready, capacity, particles, large, small, step, time (s), meter_samples."""
        return _as_dict(self._info())

    @property
    def dimension(self) -> int:
        return int(self._info().dimension)

    @property
    def capacity(self) -> int:
        return int(self._info().capacity)

    def __len__(self) -> int:
        return int(self._info().particles)

    @property
    def n_particles(self) -> int:
        return len(self)

    @property
    def step_count(self) -> int:
        return int(self._info().step)

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self._info().time)

    @property
    def ready(self) -> bool:
        return bool(self._info().ready)

    @property
    def params(self) -> Params:
        """A copy of the system's parameters."""
        p = Params()
        self._call(_lib.shaketray_get_params, byref(p))
        return p

    @property
    def counters(self) -> Dict[str, Any]:
        """Work counters, as a dict."""
        c = _Counters()
        self._call(_lib.shaketray_get_counters, byref(c))
        return _as_dict(c)

    @property
    def profile(self) -> Dict[str, Any]:
        """Where the time went since the state was set (shaketray_profile), as a dict of
        seconds per phase (neighbour_seconds, force_seconds, integration_seconds, ...) and
        counts (steps, order_parameter_calls). All times are 0 where the library has no
        clock (wasm32)."""
        t = _Profile()
        self._call(_lib.shaketray_get_profile, byref(t))
        return _as_dict(t)

    def _copy(self, fn: Callable[..., int], dtype: Any, ctype: Any) -> npt.NDArray[Any]:
        handle = self._live()
        needed = c_size_t()
        _check(fn(handle, None, 0, byref(needed)), handle)
        out = np.empty(needed.value, dtype=dtype)
        _check(fn(handle, out.ctypes.data_as(POINTER(ctype)), out.size, None), handle)
        return out

    @property
    def positions(self) -> npt.NDArray[np.float64]:
        """Positions in [0, W), cm: a new numpy array of shape (N, D)."""
        return self._copy(_lib.shaketray_copy_positions, np.float64, c_double).reshape(
            -1, self.dimension
        )

    @property
    def velocities(self) -> npt.NDArray[np.float64]:
        """Velocities, cm/s: a new numpy array of shape (N, D)."""
        return self._copy(_lib.shaketray_copy_velocities, np.float64, c_double).reshape(
            -1, self.dimension
        )

    @property
    def species(self) -> npt.NDArray[np.uint8]:
        """Species codes (LARGE = 0, SMALL = 1): a new numpy uint8 array of shape (N,)."""
        return self._copy(_lib.shaketray_copy_species, np.uint8, c_uint8)

    # -- observables ----------------------------------------------------------------------

    def order_parameter(self, m: int = 40) -> float:
        """Phi (Eq. 7) on an m x m grid (2D)."""
        out = c_double()
        self._call(_lib.shaketray_order_parameter, m, byref(out))
        return float(out.value)

    def large_spacing(self) -> float:
        """Current L spacing along the line, cm (1D)."""
        return float(self._get(_lib.shaketray_large_spacing, c_double))

    def mean_large_spacing(self) -> float:
        """x_ave^L over the window [meter_start, meter_end] so far, cm (1D)."""
        return float(self._get(_lib.shaketray_mean_large_spacing, c_double))

    def msd(self) -> float:
        """MSD of the L particles over the window so far, cm^2 (1D)."""
        return float(self._get(_lib.shaketray_msd, c_double))

    @property
    def meter_samples(self) -> int:
        """States the 1D meter has sampled (0 in 2D)."""
        return int(self._info().meter_samples)

    @property
    def state_hash(self) -> int:
        """The 64-bit state hash (equal to the Rust kernel's and the C library's)."""
        return int(self._get(_lib.shaketray_state_hash, c_uint64))

    # -- snapshots ------------------------------------------------------------------------

    def snapshot(self) -> bytes:
        """The whole state as bytes (restore with restore() or Simulation.from_snapshot)."""
        return self._copy(_lib.shaketray_snapshot_write, np.uint8, c_uint8).tobytes()

    def restore(self: _S, data: bytes) -> _S:
        """Replace the state by a snapshot; a refused one changes nothing."""
        buf = np.frombuffer(bytes(data), dtype=np.uint8)
        self._call(_lib.shaketray_snapshot_restore, buf.ctypes.data_as(POINTER(c_uint8)), buf.size)
        return self

    def meter_state(self) -> bytes:
        """The 1D meter's running sums as bytes: saved with a snapshot of the same step,
        they let a run stopped inside the window [tau, T] continue bit-exactly (restore
        the snapshot, then restore_meter())."""
        return self._copy(_lib.shaketray_meter_write, np.uint8, c_uint8).tobytes()

    def restore_meter(self: _S, data: bytes) -> _S:
        """Replace the 1D meter's running sums by saved ones that continue this state
        (same window, saved at this step); a refused state changes nothing."""
        buf = np.frombuffer(bytes(data), dtype=np.uint8)
        self._call(_lib.shaketray_meter_restore, buf.ctypes.data_as(POINTER(c_uint8)), buf.size)
        return self

    def __repr__(self) -> str:
        if self._handle is None:
            return "<Simulation closed>"
        return (
            f"<Simulation {self.dimension}D, {len(self)} particles, step {self.step_count}, "
            f"t = {self.time:g} s>"
        )
