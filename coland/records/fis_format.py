"""What a ``.fis`` file of ours is: MATLAB's Fuzzy Logic Toolbox format as our systems use it.

A ``.fis`` file is what MATLAB's ``readfis`` reads and ``writefis`` writes: a ``[System]``
section (Mamdani, min AND, max OR, min implication, max aggregation, centroid), one section per
input and output variable (``Range``, and ``MFk='label':'gaussmf',[sigma center]``: MATLAB's
``gaussmf`` takes σ first) and ``[Rules]`` in MATLAB's indexed syntax ``i j, o (weight) :
connection`` (1-based set indices, connection 1 = AND). Our files also carry a system's five
decision variables as comment lines ``% coland-param <name> = <value>`` before ``[System]``
(``readfis`` skips lines that start with ``%``).

What writing (:mod:`coland.records.fis_write`), parsing (:mod:`coland.records.fis_parse`) and
importing (:mod:`coland.records.fis_read`) share: the ``[System]`` values, the section names,
the comment tag, which five of the ten decision variables
(``coland/controllers/fuzzy/spec.py``) a system's file carries, and the error a file that is
not one of our systems raises.
"""

from __future__ import annotations

import numpy as np

from coland.controllers.fuzzy import spec

#: ``[System]`` keys and the values our systems have (Name is checked separately).
SYSTEM = {"Type": "mamdani", "Version": 2.0, "NumInputs": 2, "NumOutputs": 1,
          "NumRules": spec.N_IN * spec.N_IN, "AndMethod": "min", "OrMethod": "max",
          "ImpMethod": "min", "AggMethod": "max", "DefuzzMethod": "centroid"}
#: The sections of a file, in the order MATLAB writes them.
SECTIONS = ("System", "Input1", "Input2", "Output1", "Rules")
#: The tag of the comment lines that carry the exact decision variables.
PARAM_TAG = "coland-param"


class FisFormatError(ValueError):
    """A ``.fis`` file that is not one of our two systems; the message names line and field."""


def format_error(line: int, what: str) -> FisFormatError:
    """A :class:`FisFormatError` whose message starts with the line number (0: no line)."""
    return FisFormatError(f"line {line}: {what}" if line else what)


def param_names(fis: spec.FisDef) -> tuple[str, ...]:
    """Names of the five decision variables of ``fis``, in spec order."""
    return tuple(v.name for v in variables_of(fis))


def variables_of(fis: spec.FisDef) -> tuple[spec.Variable, ...]:
    """The five :data:`spec.VARIABLES` of ``fis``, in spec order."""
    return tuple(spec.VARIABLES[k] for k in indices_of(fis))


def indices_of(fis: spec.FisDef) -> np.ndarray:
    """Positions of this system's 5 variables in the 10-vector (from :func:`spec.split`)."""
    return spec.split(np.arange(len(spec.VARIABLES))[None, :])[fis.name][0]


def check_vector(x: np.ndarray) -> np.ndarray:
    """The 10-vector ``x`` (shape (10,) or (1, 10)) as floats, checked against the spec bounds.

    Raises:
        ValueError: For another shape or a value outside the bounds.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim == 2 and a.shape[0] == 1:
        a = a[0]
    if a.shape != (len(spec.NAMES),):
        raise ValueError(f"expected {len(spec.NAMES)} fuzzy parameters, got shape {a.shape}")
    return spec.check_vector(a)[0]


__all__ = ["PARAM_TAG", "SECTIONS", "SYSTEM", "FisFormatError", "check_vector", "format_error",
           "indices_of", "param_names", "variables_of"]
