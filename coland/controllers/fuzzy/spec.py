"""The two fuzzy inference systems of the paper (section 3, Table 1, eq. 7) and their parameters.

Each FIS has two inputs with 7 Gaussian sets (NB NM NS ZE PS PM PB, indices −3…+3) and one output
with 13 (NB N2XL NXL NL NM NS ZE PS PM PL PXL P2XL PB, indices −6…+6). The sets of a variable are
symmetric and evenly spaced over its universe [−span, span]: input centers span·k/3, output
centers span·m/6, all σ = ratio × spacing. The rule base is the diagonal rule
**output index = input-1 index + input-2 index** (49 rules): all 20 rules printed in the
paper's Table 1 satisfy it, and it explains why there are exactly 13 output sets.

Signals, signs and units (our choice; the paper gives the signals, not their sign):

* every input is a deviation *state − reference*; a positive deviation means "too high / too
  steep upward", which needs a nose-down correction, i.e. a positive increment (positive
  elevator and positive TVC both pitch the nose down), so PB ∧ PB → PB is the right sense;
* TVC FIS: input 1 = ḣ − ḣ_cmd [m/s], input 2 = γ − γ_cmd [deg] (Table 1's "if ḣ is … and γ
  is …"), output = ΔδT [deg];
* elevator FIS: input 1 = γ − γ_cmd [deg], input 2 = α − α_trim [deg] (the paper's α signal adds
  pitch stiffness; γ carries the guidance), output = Δδe [deg].

The outputs are increments around the trim deflections (the paper's "angle changes").

The decision vector (the paper's 10 NSGA-II variables; README, design notes): for each FIS, in this
order, span of input 1, span of input 2, span of output, σ/spacing ratio of the inputs, σ/spacing
ratio of the output. :data:`VARIABLES` names them with their bounds, in one place.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

IN_LABELS = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
OUT_LABELS = ("NB", "N2XL", "NXL", "NL", "NM", "NS", "ZE", "PS", "PM", "PL", "PXL", "P2XL", "PB")
N_IN = len(IN_LABELS)
N_OUT = len(OUT_LABELS)


def diagonal_rules() -> np.ndarray:
    """The 7×7 rule table: ``rules[i, j]`` = output set index (0…12) for input sets i, j."""
    i = np.arange(N_IN)
    return (i[:, None] - 3) + (i[None, :] - 3) + 6


#: The 20 rules printed in the paper's Table 1, in its order (TVC FIS: if ḣ is A and γ is B then
#: U_TVC is C).
TABLE1 = (
    ("NB", "NS", "NXL"), ("NB", "NM", "N2XL"), ("NB", "NB", "NB"), ("PM", "PS", "PL"),
    ("PM", "PM", "PXL"), ("PM", "PB", "P2XL"), ("PM", "NS", "PS"), ("PM", "NM", "ZE"),
    ("PM", "NB", "NS"), ("NM", "PS", "NS"), ("NM", "PM", "ZE"), ("NM", "PB", "PS"),
    ("NM", "NS", "NL"), ("NM", "NM", "NXL"), ("NM", "NB", "N2XL"), ("PS", "NS", "ZE"),
    ("PS", "NM", "NS"), ("PS", "PS", "PM"), ("PS", "PM", "PL"), ("PS", "PB", "PXL"),
)


@dataclass(frozen=True)
class FisDef:
    """One FIS: names and units of its variables, its rule table, its universe resolution."""

    name: str
    inputs: tuple[str, str]
    output: str
    rules: np.ndarray
    n_points_in: int = 101
    n_points_out: int = 101


TVC = FisDef("tvc", ("hdot_dev_mps", "gamma_dev_deg"), "tvc_delta_deg", diagonal_rules())
ELEVATOR = FisDef("elevator", ("gamma_dev_deg", "alpha_dev_deg"), "elevator_delta_deg",
                  diagonal_rules())
SYSTEMS = (TVC, ELEVATOR)


@dataclass(frozen=True)
class Variable:
    """One decision variable: name, bounds and its hand-tuned value."""

    name: str
    lower: float
    upper: float
    hand_tuned: float
    doc: str


#: The 10 decision variables, in vector order, with their bounds (the one place they are set).
#: The hand-tuned values come from a hand-guided search on the two shipped scenarios (with the
#: pitch damper and coordination of those scenarios): every agent lands together (spread < 1 s)
#: with a sink below 1 m/s, clears the obstacle, |δT| well inside ±15°. The default controller
#: (:data:`DEFAULT`) is the NSGA-II vector of :data:`TUNED_FILE`, which is no worse than them on
#: both scenarios (``docs/accept_tuned.py``; README, Tuning); ``--params hand-tuned`` flies them.
VARIABLES = (
    Variable("tvc_in1_span_mps", 0.5, 10.0, 5.0, "TVC FIS: span of ḣ deviation [m/s]"),
    Variable("tvc_in2_span_deg", 0.5, 10.0, 5.5, "TVC FIS: span of γ deviation [deg]"),
    Variable("tvc_out_span_deg", 1.0, 15.0, 2.5, "TVC FIS: span of ΔδT [deg]"),
    Variable("tvc_in_sigma_ratio", 0.2, 1.5, 1.2, "TVC FIS: input σ / set spacing"),
    Variable("tvc_out_sigma_ratio", 0.2, 1.5, 1.4, "TVC FIS: output σ / set spacing"),
    Variable("ele_in1_span_deg", 0.5, 10.0, 2.0, "elevator FIS: span of γ deviation [deg]"),
    Variable("ele_in2_span_deg", 0.5, 10.0, 8.0, "elevator FIS: span of α deviation [deg]"),
    Variable("ele_out_span_deg", 1.0, 20.0, 10.0, "elevator FIS: span of Δδe [deg]"),
    Variable("ele_in_sigma_ratio", 0.2, 1.5, 1.0, "elevator FIS: input σ / set spacing"),
    Variable("ele_out_sigma_ratio", 0.2, 1.5, 0.5, "elevator FIS: output σ / set spacing"),
)
NAMES = tuple(v.name for v in VARIABLES)
LOWER = np.array([v.lower for v in VARIABLES])
UPPER = np.array([v.upper for v in VARIABLES])
HAND_TUNED = np.array([v.hand_tuned for v in VARIABLES])

TUNED_FILE = Path(__file__).resolve().parent / "params" / "tuned.json"
TUNED2_FILE = TUNED_FILE.with_name("tuned2.json")
"""The shipped NSGA-II parameter file (``coland optimize`` + ``docs/accept_tuned.py``; its
``provenance`` holds the commands, budget, seed, date and code version that produced it)."""


def bound_error(v: Variable, value: float) -> str | None:
    """Why ``value`` is not a value of decision variable ``v`` (not finite, outside its
    bounds), or None: the one check of the bounds, which every reader of parameters calls."""
    if not math.isfinite(value):
        return f"must be a finite number (got {value!r})"
    if not v.lower <= value <= v.upper:
        return f"must lie in [{v.lower}, {v.upper}] (got {value!r})"
    return None


def check_vector(x: np.ndarray) -> np.ndarray:
    """``x`` as a float array of shape (n, 10) (or (10,) → (1, 10)); ValueError when outside
    the bounds or not finite, naming the variable."""
    a = np.atleast_2d(np.asarray(x, dtype=float))
    if a.ndim != 2 or a.shape[1] != len(VARIABLES):
        raise ValueError(f"expected {len(VARIABLES)} fuzzy parameters, got shape {a.shape}")
    for k, v in enumerate(VARIABLES):
        for value in a[:, k]:
            why = bound_error(v, float(value))
            if why:
                raise ValueError(f"{v.name}: {why}")
    return a


SHIPPED = {"tuned2": TUNED2_FILE, "tuned": TUNED_FILE, "hand-tuned": None}
"""The parameter vectors coland ships, by name: ``tuned2`` (:data:`TUNED2_FILE`, the default
controller since scenario version 3: NSGA-II on both v2 scenarios with the whole-flight
tracking bounds and the extended vector, whose four gains are the scenario schema's defaults,
the damper raised to 0.5 s after campaigns; its provenance holds the commands), ``tuned``
(:data:`TUNED_FILE`: the paper's problem on scenario1.v1, flown by versions 1 and 2 with the
gains k_q 0.5 s, k_h 0.3 deg/m, lead 1.0 s, T_ref 120 N, which those files pin) and
``hand-tuned`` (:data:`HAND_TUNED`, the vector both were measured against, with the same gains
as ``tuned``)."""

DEFAULT_NAME = "tuned2"
"""The shipped vector a scenario flies when it names none (:data:`DEFAULT`)."""


def shipped_vector(name: str) -> np.ndarray:
    """The vector of a shipped parameter set (a copy). The package's own file is read here, at
    the first call, never at import: a defect in it is a packaging error, not a user's (user
    files go through :func:`coland.records.params.load_params`)."""
    return _shipped(name).copy()


def shipped_scenario_fields(name: str) -> dict[str, float]:
    """The scenario fields a shipped vector flies (its file's ``provenance.scenario_fields``,
    keyed by dotted path: ``controller.fuzzy.k_q_s``); empty for a vector that flies the
    scenario's own (``tuned``, ``hand-tuned``)."""
    fields = _shipped_doc(name).get("provenance", {}).get("scenario_fields", {})
    return {str(k): float(v) for k, v in fields.items()}


@functools.cache
def _shipped_doc(name: str) -> dict:
    """The parsed file of a shipped set (empty for one without a file: ``hand-tuned``)."""
    if name not in SHIPPED:
        raise ValueError(f"unknown shipped parameter set {name!r} (shipped: "
                         f"{', '.join(SHIPPED)})")
    path = SHIPPED[name]
    return {} if path is None else json.loads(path.read_text(encoding="utf-8"))


@functools.cache
def _shipped(name: str) -> np.ndarray:
    doc = _shipped_doc(name)
    if not doc:
        return HAND_TUNED.copy()
    values = doc["variables"]
    if sorted(values) != sorted(NAMES):
        raise RuntimeError(f"{SHIPPED[name]}: variables {sorted(values)} are not "
                           f"{sorted(NAMES)}")
    return check_vector(np.array([float(values[n]) for n in NAMES]))[0]


def vector_sha256(x: np.ndarray) -> str:
    """Content hash of a parameter vector: SHA-256 of its values as float64 bytes (spec order),
    so two vectors have the same hash exactly when every bit agrees."""
    a = check_vector(x)[0]
    return hashlib.sha256(np.ascontiguousarray(a, dtype="<f8").tobytes()).hexdigest()


def __getattr__(name: str) -> np.ndarray:
    """``TUNED`` (the NSGA-II vector of :data:`TUNED_FILE`, ``--params tuned``) and ``DEFAULT``
    (the default controller's vector: the tuned one), read on first use (PEP 562)."""
    if name == "TUNED":
        return _shipped("tuned").copy()
    if name == "DEFAULT":
        return _shipped(DEFAULT_NAME).copy()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Sampled:
    """The sampled sets of one FIS for n parameter rows (what both backends evaluate).

    ``u1, u2`` (n × P_in) and ``uo`` (n × P_out) are the universes (``np.linspace``); ``mf1, mf2``
    (n × 7 × P_in) and ``mfo`` (n × 13 × P_out) the membership samples, computed with exactly
    scikit-fuzzy's ``gaussmf`` expression so both backends see identical numbers.
    """

    fis: FisDef
    u1: np.ndarray
    u2: np.ndarray
    uo: np.ndarray
    mf1: np.ndarray
    mf2: np.ndarray
    mfo: np.ndarray
    centers1: np.ndarray
    centers2: np.ndarray
    centerso: np.ndarray
    sigma1: np.ndarray
    sigma2: np.ndarray
    sigmao: np.ndarray


def gaussmf(x: np.ndarray, mean: float, sigma: float) -> np.ndarray:
    """Eq. (7), μ = exp(−(x − c)² / (2σ²)), written exactly as ``skfuzzy.gaussmf``."""
    return np.exp(-((x - mean) ** 2.0) / (2 * sigma**2.0))


def _variable(span: float, n_sets: int, ratio: float, n_points: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    u = np.linspace(-span, span, n_points)
    half = (n_sets - 1) // 2
    spacing = span / half
    centers = np.array([spacing * k for k in range(-half, half + 1)])
    sigma = ratio * spacing
    mf = np.stack([gaussmf(u, c, sigma) for c in centers])
    return u, mf, centers, sigma


def split(x: np.ndarray) -> dict[str, np.ndarray]:
    """Per-FIS parameter columns of a (n × 10) vector batch: name → (n × 5) block."""
    return {"tvc": x[:, 0:5], "elevator": x[:, 5:10]}


def sample(fis: FisDef, block: np.ndarray) -> Sampled:
    """Sample ``fis`` for every row of ``block`` (n × 5: span1, span2, span_out, r_in, r_out)."""
    rows = [(_variable(b[0], N_IN, b[3], fis.n_points_in),
             _variable(b[1], N_IN, b[3], fis.n_points_in),
             _variable(b[2], N_OUT, b[4], fis.n_points_out)) for b in np.atleast_2d(block)]

    def stack(v: int, k: int) -> np.ndarray:
        return np.ascontiguousarray(np.stack([r[v][k] for r in rows]))

    return Sampled(fis=fis, u1=stack(0, 0), u2=stack(1, 0), uo=stack(2, 0),
                   mf1=stack(0, 1), mf2=stack(1, 1), mfo=stack(2, 1),
                   centers1=stack(0, 2), centers2=stack(1, 2), centerso=stack(2, 2),
                   sigma1=np.array([r[0][3] for r in rows]),
                   sigma2=np.array([r[1][3] for r in rows]),
                   sigmao=np.array([r[2][3] for r in rows]))


def stack(a: Sampled, b: Sampled) -> Sampled:
    """The rows of ``a`` then those of ``b`` as one Sampled, so one engine call evaluates both
    FIS (they must share the rule table and the universe resolutions)."""
    if not (np.array_equal(a.fis.rules, b.fis.rules) and a.mf1.shape[1:] == b.mf1.shape[1:]
            and a.mfo.shape[1:] == b.mfo.shape[1:]):
        raise ValueError(f"cannot stack FIS {a.fis.name!r} and {b.fis.name!r}: rule tables or "
                         "resolutions differ")

    def cat(name: str) -> np.ndarray:
        return np.ascontiguousarray(np.concatenate([getattr(a, name), getattr(b, name)]))

    names = ("u1", "u2", "uo", "mf1", "mf2", "mfo", "centers1", "centers2", "centerso",
             "sigma1", "sigma2", "sigmao")
    return Sampled(fis=a.fis, **{n: cat(n) for n in names})
