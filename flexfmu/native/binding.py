"""ctypes binding of the native kernel (``src/flexfmu_kernel.h``): plant images in,
arrays out, a failed call raised with the kernel's message. No physics here.

``pip install`` compiles the kernel into this folder (``setup.py``); :func:`library_path`
finds it.
"""

from __future__ import annotations

import ctypes as C
import functools
import importlib.machinery
from pathlib import Path

import numpy as np

from ..errors import InputError, SolverError

HERE = Path(__file__).resolve().parent
SOURCES = HERE / "src"
EVENT_CONTROL, EVENT_RECORD = 1, 2
_IMAGE, _MEMORY, _ARGUMENT, _SOLVER = 1, 2, 3, 4
_COUNT = {"inputs": 0, "sensors": 1, "coordinates": 2, "constraints": 3, "modes": 4,
          "positions": 5}

_dp = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
_ip = np.ctypeslib.ndpointer(np.int32, flags="C_CONTIGUOUS")


class KernelUnavailable(InputError):
    """The compiled kernel is not there (the package was not installed with pip)."""


class _Counters(C.Structure):
    _fields_ = [("steps", C.c_long), ("iterations", C.c_long), ("factorizations", C.c_long),
                ("rejected", C.c_long)]


def library_path() -> Path | None:
    """The compiled kernel beside this module, or None."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = HERE / f"_kernel{suffix}"
        if path.exists():
            return path
    return None


def load_library(path: Path | None = None) -> C.CDLL:
    """The kernel library at ``path`` (default: the installed one), with its prototypes."""
    path = path or library_path()
    if path is None:
        raise KernelUnavailable("the native kernel is not built: pip install compiles it "
                                "with a C compiler (install one, then pip install -e . again)",
                                field="kernel", value=str(HERE))
    return _prototyped(str(path))


@functools.cache          # one library object per file: the process loads it once anyway
def _prototyped(path: str) -> C.CDLL:
    lib = C.CDLL(path)
    P, I, S, D = C.c_void_p, C.c_int, C.c_size_t, C.c_double
    msg = (C.c_char_p, S)
    for name, res, args in [
            ("fx_plant_load", I, [C.c_char_p, S, C.POINTER(P), *msg]),
            ("fx_plant_free", None, [P]),
            ("fx_plant_count", I, [P, I]),
            ("fx_plant_name", C.c_char_p, [P, I, I]),
            ("fx_instance_new", I, [P, C.POINTER(P), *msg]),
            ("fx_instance_free", None, [P]),
            ("fx_reset", I, [P]),
            ("fx_message", C.c_char_p, [P]),
            ("fx_set_solver", I, [P, D, D, D, D, I]),
            ("fx_set_input", I, [P, I, D]),
            ("fx_get_input", D, [P, I]),
            ("fx_time", D, [P]),
            ("fx_advance_to", I, [P, D]),
            ("fx_sensors", I, [P, _dp]),
            ("fx_sensor_value", I, [P, I, _dp]),
            ("fx_constraint_residual", D, [P]),
            ("fx_positions", None, [P, _dp]),
            ("fx_velocities", None, [P, _dp]),
            ("fx_run_events", I, [P, _dp, _ip, S, _dp, _dp, _dp, C.POINTER(S)]),
            ("fx_state_size", S, [P]),
            ("fx_get_state", I, [P, _dp, S]),
            ("fx_set_state", I, [P, _dp, S]),
            ("fx_get_counters", None, [P, C.POINTER(_Counters)])]:
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    return lib


class NativePlant:
    """A plant image loaded into the kernel (immutable; shared by its instances)."""

    def __init__(self, image: bytes, *, library: Path | None = None):
        self.lib = load_library(library)
        self.image = bytes(image)
        handle, message = C.c_void_p(), C.create_string_buffer(512)
        status = self.lib.fx_plant_load(self.image, len(self.image), C.byref(handle), message,
                                        len(message))
        if status:
            raise InputError(message.value.decode(), field="plant image", value=len(self.image))
        self._handle = handle
        count = lambda what: self.lib.fx_plant_count(handle, _COUNT[what])
        self.inputs = [self.lib.fx_plant_name(handle, 0, k).decode() for k in range(count("inputs"))]
        self.sensors = [self.lib.fx_plant_name(handle, 1, k).decode() for k in range(count("sensors"))]
        self.n_coordinates, self.n_constraints = count("coordinates"), count("constraints")
        self.n_positions = count("positions")      # r (3), A (9), a (m) per body

    def __del__(self):
        if getattr(self, "_handle", None):
            self.lib.fx_plant_free(self._handle)
            self._handle = None

    def instance(self) -> "NativeInstance":
        return NativeInstance(self)


class NativeInstance:
    """One integrator of a :class:`NativePlant`: held inputs, steps, sensors, state."""

    def __init__(self, plant: NativePlant):
        self.plant, self.lib = plant, plant.lib
        handle, message = C.c_void_p(), C.create_string_buffer(512)
        status = self.lib.fx_instance_new(plant._handle, C.byref(handle), message, len(message))
        if status:
            raise SolverError(message.value.decode())
        self._handle = handle

    def __del__(self):
        if getattr(self, "_handle", None):
            self.lib.fx_instance_free(self._handle)
            self._handle = None

    def _check(self, status: int) -> None:
        if status:
            text = self.lib.fx_message(self._handle).decode()
            raise (SolverError if status == _SOLVER else InputError)(text)

    @property
    def t(self) -> float:
        return self.lib.fx_time(self._handle)

    def set_solver(self, step: float, rho_inf: float, newton_tol: float,
                   tolerance: float | None = None, reuse_lu: bool = False) -> None:
        """Generalized-alpha settings (see GeneralizedAlpha); tolerance None: fixed step."""
        self._check(self.lib.fx_set_solver(self._handle, step, rho_inf, newton_tol,
                                           tolerance or 0.0, int(reuse_lu)))

    def set_input(self, name: str, value: float) -> None:
        self._check(self.lib.fx_set_input(self._handle, self.plant.inputs.index(name), value))

    def input(self, name: str) -> float:
        return self.lib.fx_get_input(self._handle, self.plant.inputs.index(name))

    def advance_to(self, t: float) -> None:
        self._check(self.lib.fx_advance_to(self._handle, t))

    def sensors(self) -> np.ndarray:
        out = np.zeros(len(self.plant.sensors))
        self._check(self.lib.fx_sensors(self._handle, out))
        return out

    def sensor(self, k: int) -> float:
        """Sensor k alone (the FMU forms each output so, when it is asked for)."""
        out = np.zeros(1)
        self._check(self.lib.fx_sensor_value(self._handle, k, out))
        return float(out[0])

    def constraint_residual(self) -> float:
        return self.lib.fx_constraint_residual(self._handle)

    def run_events(self, times: np.ndarray, flags: np.ndarray):
        """Sensor rows, residuals and positions (rows of r, A, a per body, as
        :meth:`positions`) at the recorded events, and the failure message (None when
        every event was reached)."""
        times = np.ascontiguousarray(times, float)
        flags = np.ascontiguousarray(flags, np.int32)
        n_rec = int(np.count_nonzero(flags & EVENT_RECORD))
        values = np.zeros((max(n_rec, 1), len(self.plant.sensors)))
        residuals = np.zeros(max(n_rec, 1))
        positions = np.zeros((max(n_rec, 1), self.plant.n_positions))
        rows = C.c_size_t(0)
        status = self.lib.fx_run_events(self._handle, times, flags, times.size, values,
                                        residuals, positions, C.byref(rows))
        k = rows.value
        failure = self.lib.fx_message(self._handle).decode() if status else None
        return values[:k], residuals[:k], positions[:k], failure

    def velocities(self) -> np.ndarray:
        """The velocities of all bodies now, as the Python path's w."""
        out = np.zeros(self.plant.n_coordinates)
        self.lib.fx_velocities(self._handle, out)
        return out

    def positions(self) -> np.ndarray:
        """The positions now: per body r (3) [m], A (3 x 3, row by row), a (m)."""
        out = np.zeros(self.plant.n_positions)
        self.lib.fx_positions(self._handle, out)
        return out

    def get_state(self) -> np.ndarray:
        out = np.zeros(self.lib.fx_state_size(self._handle))
        self._check(self.lib.fx_get_state(self._handle, out, out.size))
        return out

    def set_state(self, state: np.ndarray) -> None:
        state = np.ascontiguousarray(state, float)
        self._check(self.lib.fx_set_state(self._handle, state, state.size))

    def reset(self) -> None:
        self._check(self.lib.fx_reset(self._handle))

    @property
    def counters(self) -> dict:
        c = _Counters()
        self.lib.fx_get_counters(self._handle, C.byref(c))
        return {name: getattr(c, name) for name, _ in _Counters._fields_}
