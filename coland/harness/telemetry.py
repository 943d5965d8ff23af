"""Telemetry schema and the in-memory table a flight records (the CSV file format is
:mod:`coland.records.telemetry_csv`).

The telemetry table is the one record of a run: metrics, replays and plots are computed from it,
never from the live simulation. One row is one agent at one tick. Columns start
``tick,time_s,agent``, units are in the column names, and the canonical order is :data:`COLUMNS`
with the extra float columns inserted before ``status``: the measured signals when the scenario
has sensors (:data:`MEASURED`, ``h_meas_m``, …; the existing columns stay the true state), then
the columns the flying components declare (a controller's ``TELEMETRY`` names, e.g. the fuzzy
allocator's FIS signals).

A flight records raw SI rows into a :class:`Recorder` (the tick loop only copies three small
matrices per logged tick); :meth:`Recorder.emit` converts them once into a :class:`TelemetryLog`,
whose :meth:`TelemetryLog.to_frame` is the table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from coland.controllers import signals as sig
from coland.controllers.jit import kernel
from coland.harness.fdm import EXTRA
from coland.harness.fdm import E as XE

COLUMNS: tuple[str, ...] = (
    "tick",
    "time_s",
    "agent",
    "x_m",
    "y_m",
    "h_m",
    "speed_mps",
    "alpha_deg",
    "alpha_trim_deg",
    "gamma_deg",
    "theta_deg",
    "phi_deg",
    "psi_deg",
    "q_degps",
    "hdot_mps",
    "nz_g",
    "elevator_deg",
    "elevator_trim_deg",
    "tvc_deg",
    "throttle",
    "thrust_n",
    "h_ref_m",
    "hdot_ref_mps",
    "h_cons_m",
    "wow",
    "J1_cum",
    "J2_cum",
    "status",
)
"""Core columns in file order; extra float columns go between ``J2_cum`` and ``status``."""

UNITS: dict[str, str] = {
    "tick": "integer tick count since the start of the run; time_s = tick * dt [-]",
    "time_s": "simulation time [s]",
    "agent": "agent id [-]",
    "x_m": "along-track position of the CG from the start point [m]",
    "y_m": "cross-track position of the CG from the start point [m]",
    "h_m": "height of the CG above the ground [m]",
    "speed_mps": "true airspeed [m/s]",
    "alpha_deg": "angle of attack [deg]",
    "alpha_trim_deg": "trim angle of attack at the current height [deg]",
    "gamma_deg": "flight-path angle, positive climbing [deg]",
    "theta_deg": "pitch angle [deg]",
    "phi_deg": "roll angle [deg]",
    "psi_deg": "heading angle [deg]",
    "q_degps": "pitch rate [deg/s]",
    "hdot_mps": "vertical speed, positive up [m/s]",
    "nz_g": "load factor [g]",
    "elevator_deg": "elevator deflection [deg]",
    "elevator_trim_deg": "trim elevator at the current height, the origin of J1 [deg]",
    "tvc_deg": "thrust-vectoring nozzle angle [deg]",
    "throttle": "throttle command, 0..1 [-]",
    "thrust_n": "engine thrust [N]",
    "h_ref_m": "height reference from coordination [m]",
    "hdot_ref_mps": "vertical-speed reference from coordination, positive up [m/s]",
    "h_cons_m": ("consensus target height: the leader's reference plus this agent's offset; "
                 "NaN without coordination [m]"),
    "wow": "main gear weight-on-wheels, 0/1 [-]",
    "J1_cum": "cumulative integral of (elevator - elevator_trim)^2 dt [deg^2 s]",
    "J2_cum": "cumulative integral of (tvc - tvc_trim)^2 dt [deg^2 s]",
    "status": "'flying' while flying; the agent's last row holds its termination reason [-]",
}
"""Short description and unit of every core column (for documentation)."""

#: Units of the extra columns of the components coland ships (a component declares its columns
#: in its ``TELEMETRY`` tuple; the fuzzy allocator's are its crisp FIS inputs, in the FIS's own
#: units, and outputs before saturation).
UNITS.update({
    "fis_tvc_in1": "TVC FIS input 1: hdot - hdot_cmd [m/s]",
    "fis_tvc_in2": "TVC FIS input 2: gamma - gamma_cmd [deg]",
    "fis_tvc_out_deg": "TVC FIS output: TVC increment before saturation [deg]",
    "fis_ele_in1": "elevator FIS input 1: gamma - gamma_cmd [deg]",
    "fis_ele_in2": "elevator FIS input 2: alpha - alpha_trim [deg]",
    "fis_ele_out_deg": "elevator FIS output: elevator increment before saturation [deg]",
    "speedbrake_cmd": "speed-brake command of the energy manager, 0..1 of CDsb [-]",
})
FLYING = "flying"
RAD2DEG = 180.0 / math.pi
RAD2_TO_DEG2 = RAD2DEG * RAD2DEG

#: The measured signals (a scenario with ``[sensors]``, :mod:`coland.harness.sensors`): one
#: column per column of ``signals.STATE``, in that order, with the factor from the state's
#: SI/rad unit to the column's. They hold what the controllers used: the measurement of the
#: last controller tick.
MEASURED_COLUMNS: tuple[str, ...] = (
    "x_meas_m", "y_meas_m", "h_meas_m", "speed_meas_mps", "alpha_meas_deg", "gamma_meas_deg",
    "theta_meas_deg", "phi_meas_deg", "psi_meas_deg", "p_meas_degps", "q_meas_degps",
    "r_meas_degps", "hdot_meas_mps")
MEASURED: tuple[tuple[str, float], ...] = tuple(
    (c, RAD2DEG if c.endswith(("_deg", "_degps")) else 1.0) for c in MEASURED_COLUMNS)
_UNIT = {"m": "m", "mps": "m/s", "deg": "deg", "degps": "deg/s"}
UNITS.update({c: f"measured {what} (sensors on): what the controllers used "
                 f"[{_UNIT[c.split('_')[-1]]}]"
              for c, what in zip(MEASURED_COLUMNS, (
                  "along-track position", "cross-track position", "height", "airspeed",
                  "angle of attack", "flight-path angle", "pitch angle", "roll angle",
                  "heading", "roll rate", "pitch rate", "yaw rate", "vertical speed"),
                  strict=True)})

INT_COLUMNS: tuple[str, ...] = ("tick", "wow")
STR_COLUMNS: tuple[str, ...] = ("agent", "status")
_NOT_IN_VALUES: frozenset[str] = frozenset(("tick", "time_s", "agent", "status"))
_STR_DTYPE = "str"  # the default string dtype of the installed pandas


def canonical_columns(extra_columns: Sequence[str] = ()) -> tuple[str, ...]:
    """Return the column order for a table with the given extra float columns.

    Args:
        extra_columns: Names of extra float columns, in the order they should appear.

    Returns:
        Core columns up to ``J2_cum``, then ``extra_columns``, then ``status``.

    Raises:
        ValueError: If an extra column repeats or clashes with a core column.
    """
    extras = tuple(extra_columns)
    clashes = sorted(set(extras) & set(COLUMNS))
    if clashes:
        raise ValueError(f"extra columns clash with core telemetry columns: {clashes}")
    if len(set(extras)) != len(extras):
        dupes = sorted({c for c in extras if extras.count(c) > 1})
        raise ValueError(f"extra columns are repeated: {dupes}")
    return COLUMNS[:-1] + extras + COLUMNS[-1:]


class TelemetryLog:
    """Append-only, in-memory telemetry sink for one run.

    The simulation loop calls :meth:`append` once per tick with arrays for the agents logged at
    that tick. Appending only validates and copies the arrays (so later writes to the caller's
    buffers cannot change the log); the table is assembled once by :meth:`to_frame`.

    Args:
        agent_ids: Id of every agent; ``append`` refers to agents by index into this list.
        extra_columns: Extra float columns, placed after ``J2_cum`` and before ``status``.

    Raises:
        ValueError: If agent ids are not unique non-empty strings or extra columns clash.
    """

    def __init__(self, agent_ids: Sequence[str], extra_columns: Sequence[str] = ()) -> None:
        ids = tuple(agent_ids)
        if not all(isinstance(a, str) and a for a in ids):
            raise ValueError(f"agent ids must be non-empty strings, got {ids!r}")
        if len(set(ids)) != len(ids):
            raise ValueError(f"agent ids must be unique, got {ids!r}")
        self._agent_ids = np.array(ids, dtype=object)
        self._columns = canonical_columns(extra_columns)
        self._value_columns = tuple(c for c in self._columns if c not in _NOT_IN_VALUES)
        self._value_set = frozenset(self._value_columns)
        self._ticks: list[np.ndarray] = []
        self._times: list[np.ndarray] = []
        self._agents: list[np.ndarray] = []
        self._status: list[np.ndarray] = []
        self._values: dict[str, list[np.ndarray]] = {c: [] for c in self._value_columns}
        self._rows = 0

    @property
    def agent_ids(self) -> tuple[str, ...]:
        """Agent ids, in the order used by the ``agents`` indices of :meth:`append`."""
        return tuple(self._agent_ids)

    @property
    def columns(self) -> tuple[str, ...]:
        """Columns of :meth:`to_frame`, in order."""
        return self._columns

    def __len__(self) -> int:
        """Number of rows logged so far."""
        return self._rows

    def append(
        self,
        tick: int | np.ndarray,
        time_s: float | np.ndarray,
        agents: np.ndarray,
        values: Mapping[str, np.ndarray],
        status: Sequence[str],
    ) -> None:
        """Log one tick for the given agents.

        Args:
            tick: Integer tick of this row block, or one tick per row (a 1-D integer array
                aligned with ``agents``: the fleet logs a whole run in one call).
            time_s: Simulation time of the tick [s], or one time per row.
            agents: 1-D integer indices into ``agent_ids`` of the agents logged at this tick.
            values: Every column except ``tick``, ``time_s``, ``agent`` and ``status``, each a
                1-D array aligned with ``agents``.
            status: One status string per logged agent.

        Raises:
            ValueError: On missing or unknown keys in ``values``, misaligned lengths, agent
                indices out of range or non-integral values in an integer column.
        """
        idx = np.asarray(agents)
        if idx.ndim != 1 or not (np.issubdtype(idx.dtype, np.integer) or idx.size == 0):
            raise ValueError(f"agents must be a 1-D integer array, got {idx.dtype} {idx.shape}")
        n = idx.size
        if n and (idx.min() < 0 or idx.max() >= len(self._agent_ids)):
            raise ValueError(
                f"agent indices must lie in [0, {len(self._agent_ids)}), got {idx.tolist()}"
            )
        keys = set(values)
        if keys != self._value_set:
            missing = [c for c in self._value_columns if c not in keys]
            extra = sorted(keys - self._value_set)
            raise ValueError(f"telemetry values: missing columns {missing}, unknown {extra}")
        stat = np.array(status, dtype=object)
        if stat.shape != (n,) or not all(isinstance(s, str) for s in stat):
            raise ValueError(f"status must be {n} strings, got {list(status)!r}")
        for name in self._value_columns:
            arr = np.asarray(values[name])
            if arr.shape != (n,):
                raise ValueError(
                    f"telemetry column {name!r}: expected shape ({n},), got {arr.shape}"
                )
            if name in INT_COLUMNS:
                arr = as_int64(arr, name)
            else:
                arr = arr.astype(np.float64)  # astype copies: the log never aliases the caller
            self._values[name].append(arr)
        self._ticks.append(_per_row(tick, n, "tick", np.int64))
        self._times.append(_per_row(time_s, n, "time_s", np.float64))
        self._agents.append(idx.astype(np.int64))
        self._status.append(stat)
        self._rows += n

    def to_frame(self) -> pd.DataFrame:
        """Assemble the log into a table.

        Returns:
            One row per logged agent-tick in append order, columns in :attr:`columns` order;
            ``tick``/``wow`` int64, ``agent``/``status`` strings, everything else float64.
        """
        data: dict[str, object] = {}
        for name in self._columns:
            if name == "tick":
                data[name] = _concat(self._ticks, np.int64)
            elif name == "time_s":
                data[name] = _concat(self._times, np.float64)
            elif name == "agent":
                codes = _concat(self._agents, np.int64)
                data[name] = pd.Series(self._agent_ids[codes], dtype=_STR_DTYPE)
            elif name == "status":
                data[name] = pd.Series(_concat(self._status, object), dtype=_STR_DTYPE)
            else:
                dtype = np.int64 if name in INT_COLUMNS else np.float64
                data[name] = _concat(self._values[name], dtype)
        return pd.DataFrame(data, columns=list(self._columns))


def _per_row(value: object, n: int, name: str, dtype: type) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim == 0:
        if dtype is np.int64:
            return np.full(n, int(arr), dtype=np.int64)
        return np.full(n, float(arr), dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"telemetry {name}: expected a scalar or shape ({n},), got {arr.shape}")
    return as_int64(arr, name) if dtype is np.int64 else arr.astype(np.float64)


def as_int64(arr: np.ndarray, name: str) -> np.ndarray:
    """Convert to int64, refusing values that are not exact integers."""
    if np.issubdtype(arr.dtype, np.integer) or arr.dtype == np.bool_:
        return arr.astype(np.int64)
    as_float = arr.astype(np.float64)
    if not np.all(np.isfinite(as_float)) or np.any(as_float != np.round(as_float)):
        raise ValueError(f"integer column {name!r} holds non-integral values")
    return as_float.astype(np.int64)


def _concat(chunks: list[np.ndarray], dtype: type) -> np.ndarray:
    """Concatenate chunks (an empty list gives an empty array of ``dtype``)."""
    if not chunks:
        return np.empty(0, dtype=dtype)
    return np.concatenate(chunks).astype(dtype, copy=False)


@kernel
def _record(buf: np.ndarray, n: int, tick: int, rows: np.ndarray, X: np.ndarray,
            XEm: np.ndarray, R: np.ndarray, G: np.ndarray, Xm: np.ndarray) -> None:
    ns, ne, nr, ng, nm = X.shape[1], XEm.shape[1], R.shape[1], G.shape[1], Xm.shape[1]
    for j in range(rows.shape[0]):
        i = rows[j]
        b = buf[n + j]
        b[0] = tick
        b[1] = i
        for k in range(ns):
            b[2 + k] = X[i, k]
        for k in range(ne):
            b[2 + ns + k] = XEm[i, k]
        for k in range(nr):
            b[2 + ns + ne + k] = R[i, k]
        for k in range(ng):
            b[2 + ns + ne + nr + k] = G[i, k]
        for k in range(nm):
            b[2 + ns + ne + nr + ng + k] = Xm[i, k]


class Recorder:
    """Raw SI rows (tick, agent, X, FDM extras, R, controller columns, measured state) in a
    growing preallocated array.

    Converting to telemetry columns (degrees, names) happens once, vectorised, at the end:
    per logged tick the loop only copies a few small matrices. ``measured``: the rows carry
    the measured snapshot ``Xm`` (sensors on: the :data:`MEASURED` columns, placed before the
    controllers' columns); otherwise ``Xm`` is passed with no columns and nothing is added.
    """

    def __init__(self, n_agents: int, capacity: int, extra_columns: Sequence[str] = (),
                 measured: bool = False) -> None:
        self._probe_columns = tuple(extra_columns)
        self._nm = len(MEASURED) if measured else 0
        #: the extra columns of the log: the measured signals, then the controllers' columns
        self.extra_columns = (MEASURED_COLUMNS if measured else ()) + self._probe_columns
        self._w = 2 + len(sig.STATE) + len(EXTRA) + len(sig.REF) + len(self.extra_columns)
        self._buf = np.empty((max(capacity, 16), self._w))
        self._n = 0
        self._final: dict[int, str] = {}
        self._block: tuple[int, int, np.ndarray] = (-1, 0, np.zeros(0, dtype=np.intp))

    def add(self, tick: int, rows: np.ndarray, X: np.ndarray, XEm: np.ndarray,
            R: np.ndarray, G: np.ndarray, Xm: np.ndarray) -> None:
        """Record ``rows`` at ``tick`` (``Xm``: the measured snapshot, or no columns)."""
        k = len(rows)
        if self._n + k > len(self._buf):
            self._buf = np.concatenate([self._buf, np.empty_like(self._buf)])
        _record(self._buf, self._n, tick, rows, X, XEm, R, G, Xm)
        self._block = (tick, self._n, rows)
        self._n += k

    def add_final(self, tick: int, i: int, X: np.ndarray, XEm: np.ndarray, R: np.ndarray,
                  G: np.ndarray, Xm: np.ndarray, reason: str) -> None:
        """Record agent ``i``'s last row, which holds its termination ``reason``."""
        one = np.array([i], dtype=np.intp)
        t0, start, rows = self._block
        if t0 == tick and i in rows:  # already logged as flying at this tick: that row ends it
            at = start + int(np.flatnonzero(rows == i)[0])
            _record(self._buf, at, tick, one, X, XEm, R, G, Xm)
            self._final[at] = reason
            return
        self._final[self._n] = reason
        self.add(tick, one, X, XEm, R, G, Xm)

    def emit(self, log: TelemetryLog, dt_s: float) -> None:
        """Append every recorded row to ``log`` (made with this recorder's extra columns)."""
        b = self._buf[:self._n]
        ns, ne = len(sig.STATE), len(EXTRA)
        nr = len(sig.REF)
        x = b[:, 2:2 + ns]
        e = b[:, 2 + ns:2 + ns + ne]
        ng = len(self._probe_columns)
        r = b[:, 2 + ns + ne:2 + ns + ne + nr]
        g = b[:, 2 + ns + ne + nr:2 + ns + ne + nr + ng]
        xm = b[:, 2 + ns + ne + nr + ng:]
        ticks = b[:, 0].astype(np.int64)
        status = [FLYING] * self._n
        for row, reason in self._final.items():
            status[row] = reason
        log.append(ticks, ticks * dt_s, b[:, 1].astype(np.intp), {
            "x_m": x[:, sig.X_], "y_m": x[:, sig.Y_], "h_m": x[:, sig.H],
            "speed_mps": x[:, sig.V], "alpha_deg": x[:, sig.ALPHA] * RAD2DEG,
            "alpha_trim_deg": r[:, sig.ALPHA_TRIM] * RAD2DEG,
            "gamma_deg": x[:, sig.GAMMA] * RAD2DEG, "theta_deg": x[:, sig.THETA] * RAD2DEG,
            "phi_deg": x[:, sig.PHI] * RAD2DEG, "psi_deg": x[:, sig.PSI] * RAD2DEG,
            "q_degps": x[:, sig.Q] * RAD2DEG, "hdot_mps": x[:, sig.HDOT],
            "nz_g": e[:, XE["nz_g"]], "elevator_deg": e[:, XE["elevator_rad"]] * RAD2DEG,
            "elevator_trim_deg": r[:, sig.ELEV_TRIM] * RAD2DEG,
            "tvc_deg": e[:, XE["tvc_rad"]] * RAD2DEG, "throttle": e[:, XE["throttle"]],
            "thrust_n": e[:, XE["thrust_n"]], "h_ref_m": r[:, sig.H_REF],
            "hdot_ref_mps": r[:, sig.HDOT_REF], "h_cons_m": r[:, sig.H_CONS],
            "wow": e[:, XE["wow_main"]].astype(np.int64),
            "J1_cum": e[:, XE["J1_rad2s"]] * RAD2_TO_DEG2,
            "J2_cum": e[:, XE["J2_rad2s"]] * RAD2_TO_DEG2,
            **{name: xm[:, k] * f for k, (name, f) in enumerate(MEASURED[:self._nm])},
            **{name: g[:, k] for k, name in enumerate(self._probe_columns)},
        }, status)
