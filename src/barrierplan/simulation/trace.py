"""The record of one simulated flight: time-first NumPy arrays (docs/formats.md's trace.npz)."""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from barrierplan.errors import ScenarioError

#: Arrays of trace.npz in docs/formats.md order, then the filter's extras, with their trailing
#: shapes for the quadrotor; the :data:`INPUT_FIELDS` have the plant's ``input_dim`` columns.
FIELDS = {
    "t": (),
    "position": (3,),
    "velocity": (3,),
    "euler": (3,),
    "omega": (3,),
    "reference": (3,),
    "h0": (),
    "h1": (),
    "u_nominal": (4,),
    "u": (4,),
    "disturbance": (3,),
    "abstract_state": (),
    "filter_status": (),
    "slack": (),
}

#: The inputs: (..., N, m) with m the plant's ``input_dim`` (4 for the quadrotor, 3 for the
#: double integrator), the same m for both.
INPUT_FIELDS = ("u_nominal", "u")


@dataclasses.dataclass(frozen=True, eq=False)
class Trace:
    """A flight sampled every ``log_every`` integration steps (time is axis 0; batched: axis 1).

    Attributes
    ----------
    t : (N,) s
    position, velocity : (N, 3) m, m/s (world frame, z up)
    euler : (N, 3) rad, (roll, pitch, yaw), R = Rz(psi) Ry(theta) Rx(phi)
    omega : (N, 3) rad/s, body rates
    reference : (N, 3) m, the barrier centre r0(t)
    h0, h1 : (N,) eqs. (13), (14)
    u_nominal, u : (N, m) the tracker's and the applied input, m = the plant's ``input_dim``
        (the quadrotor's (f_z N, tau N m), the double integrator's force N)
    disturbance : (N, 3) N, the applied wind force
    abstract_state : (N,) int32, the supervisor's mode
    filter_status : (N,) int32, :class:`barrierplan.controllers.safety_filter.FilterStatus`
    slack : (N,) the barrier constraint's violation left after the filter (0 when it holds)
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    omega: np.ndarray
    reference: np.ndarray
    h0: np.ndarray
    h1: np.ndarray
    u_nominal: np.ndarray
    u: np.ndarray
    disturbance: np.ndarray
    abstract_state: np.ndarray
    filter_status: np.ndarray
    slack: np.ndarray

    def __post_init__(self):
        n = None
        width = np.shape(self.u)[-1:] if np.ndim(self.u) >= 2 else (4,)
        if width == (0,):
            raise ScenarioError("trace.u: the input has no columns")
        for name, tail in FIELDS.items():
            arr = np.asarray(getattr(self, name))
            if name in ("abstract_state", "filter_status"):
                arr = arr.astype(np.int32)
            else:
                arr = arr.astype(np.float64)
            if name in INPUT_FIELDS:
                tail = width
            if arr.ndim < 1 + len(tail) or arr.shape[arr.ndim - len(tail):] != tail:
                raise ScenarioError(f"trace.{name}: expected shape (..., N{', ' if tail else ''}"
                                    f"{', '.join(map(str, tail))}), got {arr.shape}")
            lead = arr.shape[: arr.ndim - len(tail)]
            if n is None:
                n = lead
            elif lead != n:
                raise ScenarioError(f"trace.{name}: leading shape {lead} differs from t's {n}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def is_batched(self) -> bool:
        """True for the output of ``simulate_batch`` (arrays (B, N, ...))."""
        return self.t.ndim == 2

    def __len__(self) -> int:
        return self.t.shape[-1]

    def select(self, i: int) -> Trace:
        """Return run ``i`` of a batched trace.

        Parameters
        ----------
        i : int
            Index of the run in the batch.

        Returns
        -------
        Trace
            That run's arrays, without the batch axis.

        Raises
        ------
        barrierplan.errors.ScenarioError
            The trace is not batched.
        """
        if not self.is_batched:
            raise ScenarioError("Trace.select: this trace is not batched")
        return Trace(**{k: getattr(self, k)[i] for k in FIELDS})

    def deviation(self, weights=(1.0, 1.0, 1.0)) -> np.ndarray:
        """Return ||r - r0||_W per sample, m.

        Parameters
        ----------
        weights : array_like, shape (3,), optional
            W, the norm's weights (default 1, 1, 1: the Euclidean norm).

        Returns
        -------
        numpy.ndarray
            Distance from the barrier centre, m, shape (N,) (or (B, N) for a batch).
        """
        e = self.position - self.reference
        return np.sqrt((np.asarray(weights, float) * e * e).sum(axis=-1))

    def barrier_active_fraction(self) -> float:
        """Return the fraction of samples where the filter changed the nominal input (status != INACTIVE).

        Returns
        -------
        float
            In [0, 1].
        """
        return float(np.mean(self.filter_status != 0))

    def to_npz(self, path: str | os.PathLike) -> None:
        """Write every array to ``path`` (an .npz, uncompressed).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.
        """
        np.savez(path, **{k: getattr(self, k) for k in FIELDS})

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> Trace:
        """Read a trace written by :meth:`to_npz`; missing arrays raise ScenarioError.

        Parameters
        ----------
        path : str or os.PathLike
            An .npz file written by :meth:`to_npz`.

        Returns
        -------
        Trace
            The trace it holds.

        Raises
        ------
        barrierplan.errors.ScenarioError
            An array of the trace is missing.
        """
        with np.load(path) as data:
            missing = [k for k in FIELDS if k not in data.files]
            if missing:
                raise ScenarioError(f"{path}: trace lacks arrays {', '.join(missing)}")
            return cls(**{k: data[k] for k in FIELDS})
