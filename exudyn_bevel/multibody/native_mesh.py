"""The compiled path's two implementations of a gear-mesh connector force, and the choice.

``Q = sum_j -F_j(theta, lambda, lambda') dlambda_j/dq`` over the meshes of one
ObjectGenericODE2 (:class:`exudyn_bevel.multibody.gear_mesh.MeshKinematics`, the law of
:mod:`exudyn_bevel.multibody.mesh_force`) is computed either

* **native**: the C++ module ``_native_mesh`` (built with the package from
  ``_native_mesh.cpp``): the same formulas as the Python kernel, operation for operation,
  handed to Exudyn as a plain C++ function pointer, so the solver calls it without Python and
  without an expression tree (pybind11 takes the function pointer of a bound C++ function of
  the exact std::function type; this needs the module to share pybind11's internals with
  Exudyn, :func:`native_status`); or
* **symbolic**: one Exudyn symbolic expression tree
  (:mod:`exudyn_bevel.multibody.symbolic_mesh`), at most 7 coordinates per object.

:func:`compiled_implementation` chooses: the environment variable ``EXUDYN_BEVEL_COMPILED``
= ``native`` | ``symbolic`` | ``auto`` (default: native when available, else symbolic).
"""
from __future__ import annotations

import contextlib
import os
import warnings
import weakref
from collections import deque
from dataclasses import dataclass, field
from typing import Any, ClassVar, Iterator

import exudyn as exu  # noqa: F401  (Exudyn's types registered before the check below)

from exudyn_bevel.errors import ParameterError
from exudyn_bevel.multibody.mesh_force import MeshForceLaw

try:
    from exudyn_bevel.multibody import _native_mesh as _ext
    _IMPORT_ERROR = ""
except ImportError as err:  # not built (no compiler at install time, or not Linux)
    _ext = None
    _IMPORT_ERROR = str(err)

__all__ = ["NativeMeshForce", "native_status", "native_available", "compiled_implementation",
           "native_connectors_force", "compiled_connectors_force", "IMPLEMENTATIONS",
           "ENV_VARIABLE", "using_implementation", "native_force_series"]

#: environment variable that chooses the compiled path's implementation
ENV_VARIABLE = "EXUDYN_BEVEL_COMPILED"
IMPLEMENTATIONS = ("auto", "native", "symbolic")


def native_status() -> tuple[bool, str]:
    """(usable, reason): whether the C++ module is built and shares pybind11's internals with
    Exudyn (otherwise Exudyn would wrap it in a Python call at every evaluation)."""
    if _ext is None:
        return False, f"the C++ module exudyn_bevel.multibody._native_mesh is not built " \
                      f"({_IMPORT_ERROR}); reinstall with a C++17 compiler"
    if not _ext.shares_exudyn_internals():
        return False, (f"the C++ module does not share pybind11's internals with Exudyn "
                       f"(module: {_ext.INTERNALS_ID}); rebuild with "
                       "EXUDYN_BEVEL_PYBIND11_ABI set to Exudyn's ABI tag")
    return True, "native C++ mesh force"


def native_available() -> bool:
    return native_status()[0]


def compiled_implementation() -> str:
    """"native" or "symbolic": what the compiled path uses now (module docstring)."""
    choice = os.environ.get(ENV_VARIABLE, "auto").strip().lower() or "auto"
    if choice not in IMPLEMENTATIONS:
        raise ParameterError(f"{ENV_VARIABLE} = {choice!r}; valid: {', '.join(IMPLEMENTATIONS)}")
    if choice == "symbolic":
        return "symbolic"
    ok, why = native_status()
    if choice == "native" and not ok:
        raise ParameterError(f"{ENV_VARIABLE} = 'native' but {why}")
    if not ok and not _WARNED:
        _WARNED.append(True)
        warnings.warn(f"compiled mesh forces fall back to Exudyn symbolic trees (about half the "
                      f"speed): {why}", RuntimeWarning, stacklevel=2)
    return "native" if ok else "symbolic"


_WARNED: list = []


@contextlib.contextmanager
def using_implementation(name: str | None) -> Iterator[None]:
    """Models built inside use the compiled implementation ``name`` ("native", "symbolic",
    "auto"; None: as the environment says); the environment is restored on exit."""
    if name is not None and name not in IMPLEMENTATIONS:
        raise ParameterError(f"implementation = {name!r}; valid: {', '.join(IMPLEMENTATIONS)}")
    old = os.environ.get(ENV_VARIABLE)
    if name is not None:
        os.environ[ENV_VARIABLE] = name
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(ENV_VARIABLE, None)
        else:
            os.environ[ENV_VARIABLE] = old


class _SlotPool:
    """The module's slots (one exported C++ function each), reused least recently first."""

    def __init__(self) -> None:
        self.free: deque[int] = deque(range(_ext.N_SLOTS)) if _ext is not None else deque()

    def take(self) -> int:
        if not self.free:
            raise ParameterError(f"native mesh forces: all {_ext.N_SLOTS} slots are held by "
                                 "live models; valid: at most that many compiled mesh objects "
                                 f"alive at once (or {ENV_VARIABLE}=symbolic)")
        return self.free.popleft()

    def give_back(self, slot: int) -> None:
        _ext.release(slot)
        self.free.append(slot)


_POOL = _SlotPool()


@dataclass(eq=False)
class NativeMeshForce:
    """A configured slot: ``user_function`` for Exudyn (keep this object alive as long as the
    system: its slot is released, and later reused, when it is collected); ``n_leaves`` 0
    (no expression tree)."""

    user_function: Any
    law: MeshForceLaw
    slot: int
    n_q: int
    n_leaves: int = 0
    _finalizer: Any = field(default=None, repr=False)
    implementation: ClassVar[str] = "native"

    def evaluate(self, mbs: exu.MainSystem, t: float, q, q_t) -> list[float]:
        """The generalized force at one state (the same C++ function, for tests)."""
        return list(_ext.evaluate(self.slot, float(t), [float(v) for v in q],
                                  [float(v) for v in q_t]))


def _kinematics_args(kin: Any) -> tuple:
    n = int(kin.n_q)
    zero = [0.0] * n
    theta0, omega = (0.0, 0.0) if kin.prescribed is None else kin.prescribed
    return (n, list(kin.linear.dense), -1 if kin.i_spin1 is None else int(kin.i_spin1),
            float(kin.offset_rad), 0 if kin.prescribed is None else 1, float(theta0),
            float(omega), float(kin.r1_prescribed),
            -1 if kin.i_carrier is None else int(kin.i_carrier), float(kin.k1),
            zero if kin.a_p is None else list(kin.a_p.dense),
            zero if kin.a_q is None else list(kin.a_q.dense),
            float(kin.pv), float(kin.qv), float(kin.rv), float(kin.carrier_spin_term))


def native_connectors_force(laws: list[MeshForceLaw], kinematics: list[Any]) -> NativeMeshForce:
    """The native forceUserFunction ``sum_j (-F_j) G_j`` of meshes over the same coordinates."""
    ok, why = native_status()
    if not ok:
        raise ParameterError(f"native mesh force: {why}")
    n_q = int(kinematics[0].n_q)
    meshes = [(law.kernel_args(), law.te.kernel_args(), _kinematics_args(kin))
              for law, kin in zip(laws, kinematics)]
    slot = _POOL.take()
    try:
        _ext.configure(slot, n_q, meshes)
    except Exception:
        _POOL.free.appendleft(slot)
        raise
    out = NativeMeshForce(user_function=getattr(_ext, f"force_{slot}"), law=laws[0], slot=slot,
                          n_q=n_q)
    out._finalizer = weakref.finalize(out, _POOL.give_back, slot)
    return out


def native_force_series(law: MeshForceLaw, theta1_rad, lam_m, lam_dot_m_per_s
                        ) -> tuple[Any, Any] | None:
    """(force N, stiffness N/m) of the law at many states in C++ (NaN where a state is not
    finite), or None when the module is not built; called from Python, so it does not need
    the shared internals. The arrays are float64 of one length."""
    if _ext is None:
        return None
    return _ext.force_series(law.kernel_args(), theta1_rad, lam_m, lam_dot_m_per_s)


def compiled_connectors_force(mbs: exu.MainSystem, laws: list[MeshForceLaw],
                              kinematics: list[Any]):
    """The compiled force of meshes over the same coordinates, in the implementation
    :func:`compiled_implementation` chooses (native: any number of coordinates; symbolic: at
    most :data:`~exudyn_bevel.multibody.symbolic_mesh.SYMBOLIC_MAX_COORDINATES`)."""
    if compiled_implementation() == "native":
        return native_connectors_force(laws, kinematics)
    from exudyn_bevel.multibody.symbolic_mesh import (SYMBOLIC_MAX_COORDINATES,
                                                      symbolic_connectors_force)
    n_q = int(kinematics[0].n_q)
    if n_q > SYMBOLIC_MAX_COORDINATES:
        raise ParameterError(
            f"compiled mesh force (symbolic) over {n_q} coordinates; valid: at most "
            f"{SYMBOLIC_MAX_COORDINATES} (Exudyn 1.13.6 symbolic user functions), the native "
            "implementation, or backend 'python' / 'numba'")
    return symbolic_connectors_force(mbs, laws, kinematics)
