"""The impact coefficient epsilon of eq. 2, ``E+ = epsilon E-``, four ways.

* ``"paper"`` -- :data:`PAPER_EPSILON`, the paper's empirical constant for DART (0.5).
* ``"impact"`` -- :func:`impact_epsilon`, the rigid-impact model of shared/DESIGN.md: the edge
  lands without slipping or bouncing and angular momentum about the new pivot is conserved;
  1/16 for a homogeneous cube.
* ``"online"`` -- learned from the episode's own cycles while the object rolls
  (:mod:`controllers.epsilon_online`), starting from the impact model.
* ``"calibrated"`` -- a value measured in the simulator offline (a benchmark tool,
  ``benchmarks.epsilon_calibration`` and ``benchmarks.epsilon_loop``), fitted by
  :func:`fit_epsilon` and stored in an :class:`EpsilonCache`.

:func:`resolve_epsilon` turns a model name into the number. Pure Python and numpy.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from enum import Enum
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from palm_roll_env.validation import finite_array, finite_number

__all__ = [
    "PAPER_EPSILON",
    "EpsilonCache",
    "EpsilonModel",
    "epsilon_cache_key",
    "fit_epsilon",
    "impact_epsilon",
    "resolve_epsilon",
]

PAPER_EPSILON: float = 0.5
"""The paper's dissipation coefficient (Section IV, "We set epsilon to 0.5"), tuned for DART."""


class EpsilonModel(str, Enum):
    """Where epsilon comes from: ``"paper"``, ``"impact"``, ``"online"`` or ``"calibrated"``."""

    PAPER = "paper"
    IMPACT = "impact"
    ONLINE = "online"
    CALIBRATED = "calibrated"


def _positive(name: str, value: float) -> float:
    return finite_number(name, value, 0.0, strict=True)


def _check_epsilon(name: str, value: float) -> float:
    out = finite_number(name, value, 0.0, allowed="a finite number in [0, 1] (eq. 2)")
    if out > 1.0:
        raise ValueError(f"{name}={value!r} is not allowed; give a finite number in [0, 1] (eq. 2)")
    return out


def impact_epsilon(
    mass: float, inertia_com: float, r0: ArrayLike, r1: ArrayLike, x: ArrayLike
) -> float:
    """Epsilon of eq. 2 from a rigid, no-slip, no-bounce impact of edge ``e = (r0, r1)``.

    ``epsilon = (Ic + m p)^2 / ((Ic + m d0^2)(Ic + m d1^2))`` with ``p = (x - r0).(x - r1)``,
    ``d0 = |x - r0|``, ``d1 = |x - r1|``; ``Ic`` (``inertia_com``) is the moment of inertia
    about the centre of mass ``x`` for the rolling axis; points are 2-D ``(y, z)``.

    Derivation. Just before the impact the polygon turns about ``r0`` at rate ``w-``, so
    ``v- = w- k x (x - r0)``. The impulse acts at ``r1`` only, so angular momentum about
    ``r1`` is conserved::

        H- = Ic w- + m (x - r1) x v- = w- (Ic + m (x - r0).(x - r1))
        H+ = (Ic + m d1^2) w+          (turning about r1, no slip, no bounce)

    (using ``a x (k x b) = k (a.b)`` for in-plane ``a, b``). With ``E- = (Ic + m d0^2) w-^2 / 2``
    and ``E+ = (Ic + m d1^2) w+^2 / 2``, ``E+/E-`` is the formula above. A homogeneous cube of
    side ``a``: ``Ic = m a^2/6``, ``p = 0``, ``d0^2 = d1^2 = a^2/2``, so
    ``epsilon = (1/6)^2 / (2/3)^2 = 1/16``.

    If ``Ic + m p <= 0`` (a long landing edge seen from the centre of mass at an obtuse
    angle) conservation would make the polygon turn backwards about ``r1``, pushing ``r0``
    into the palm; instead both ends stick and the polygon stops on ``e``: 0 is returned.
    """
    m = _positive("mass", mass)
    ic = _positive("inertia_com", inertia_com)
    p0, p1 = finite_array("r0", r0, (2,)), finite_array("r1", r1, (2,))
    com = finite_array("x", x, (2,))
    if np.array_equal(p0, p1):
        raise ValueError(f"r0 and r1 must differ (an edge), both are {p0.tolist()}")
    a0, a1 = com - p0, com - p1
    if float(a0[0] * a1[1] - a0[1] * a1[0]) == 0.0:
        raise ValueError(f"x={com.tolist()} must not lie on the line through r0 and r1")
    coupling = ic + m * float(np.dot(a0, a1))
    if coupling <= 0.0:
        return 0.0
    return coupling**2 / ((ic + m * float(np.dot(a0, a0))) * (ic + m * float(np.dot(a1, a1))))


def fit_epsilon(e_minus: Sequence[float], e_plus: Sequence[float]) -> float:
    """Least-squares slope through the origin of ``E+`` against ``E-`` (eq. 2), one per impact.

    ``epsilon = sum(E- E+) / sum(E-^2)``. Energies in joules, finite and >= 0, equal numbers
    of at least one sample, not all ``E-`` zero. A slope above 1 (energy gained in impacts)
    is rejected: it means the measurement is wrong.
    """
    em = finite_array("e_minus", e_minus, (None,))
    ep = finite_array("e_plus", e_plus, (None,))
    for name, arr in (("e_minus", em), ("e_plus", ep)):
        if np.any(arr < 0.0):
            raise ValueError(f"{name} must be >= 0 (kinetic energies), got {arr.tolist()}")
    if em.size != ep.size:
        raise ValueError(
            f"e_minus and e_plus must have the same length, got {em.size} and {ep.size}"
        )
    denominator = float(np.dot(em, em))
    if denominator == 0.0:
        raise ValueError("e_minus must not be all zero: the slope is undefined")
    slope = float(np.dot(em, ep)) / denominator
    if slope > 1.0:
        raise ValueError(
            f"fitted epsilon {slope!r} exceeds 1 (impacts gaining energy); check e_minus/e_plus"
        )
    return slope


def epsilon_cache_key(spec: Mapping[str, object]) -> str:
    """A stable key for :class:`EpsilonCache`: SHA-256 of ``spec`` as sorted, compact JSON.

    ``spec`` describes what epsilon depends on (prism geometry, mass, friction, simulator
    options); it must be JSON-serialisable.
    """
    try:
        text = json.dumps(spec, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"spec must be JSON-serialisable with finite numbers: {exc}") from None
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class EpsilonCache:
    """Calibrated epsilons in a JSON file ``{key: epsilon}``; a missing file is an empty cache.

    Writes go through a temporary file and :func:`os.replace`, so a reader never sees half a
    file. Keys are non-empty strings (e.g. :func:`epsilon_cache_key`), values in [0, 1].
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    def _load(self) -> dict[str, float]:
        if not self.path.exists():
            return {}
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"epsilon cache {str(self.path)!r} is unreadable: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(
                f"epsilon cache {str(self.path)!r} must hold a JSON object, got "
                f"{type(data).__name__}"
            )
        return {str(k): _check_epsilon(f"cache entry {k!r}", v) for k, v in data.items()}

    @staticmethod
    def _key(key: str) -> str:
        if not isinstance(key, str) or not key:
            raise ValueError(f"key must be a non-empty string, got {key!r}")
        return key

    def get(self, key: str) -> float | None:
        """The cached epsilon for ``key``, or None if it was never calibrated."""
        return self._load().get(self._key(key))

    def put(self, key: str, value: float) -> None:
        """Store ``value`` (in [0, 1]) under ``key``, keeping the other entries."""
        data = self._load()
        data[self._key(key)] = _check_epsilon("value", value)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=self.path.name, suffix=".tmp", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                json.dump(data, handle, indent=2, sort_keys=True)
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def resolve_epsilon(
    model: EpsilonModel | str,
    *,
    mass: float | None = None,
    inertia_com: float | None = None,
    r0: ArrayLike | None = None,
    r1: ArrayLike | None = None,
    x: ArrayLike | None = None,
    cache: EpsilonCache | None = None,
    key: str | None = None,
) -> float:
    """The epsilon of eq. 2 for ``model``.

    * ``"paper"``: :data:`PAPER_EPSILON`; no other argument is used.
    * ``"impact"``: :func:`impact_epsilon` of ``mass, inertia_com, r0, r1, x`` (all required).
    * ``"calibrated"``: ``cache.get(key)`` (both required); ValueError if not calibrated yet.
    * ``"online"`` has no one number (it is learned per episode,
      :class:`controllers.epsilon_online.OnlineEpsilon`): ValueError.
    """
    try:
        kind = EpsilonModel(model)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in EpsilonModel)
        raise ValueError(f"model must be one of {allowed}, got {model!r}") from None
    if kind is EpsilonModel.PAPER:
        return PAPER_EPSILON
    if kind is EpsilonModel.IMPACT:
        if mass is None or inertia_com is None or r0 is None or r1 is None or x is None:
            given = {"mass": mass, "inertia_com": inertia_com, "r0": r0, "r1": r1, "x": x}
            missing = ", ".join(name for name, value in given.items() if value is None)
            raise ValueError(f"model 'impact' needs {missing}")
        return impact_epsilon(mass, inertia_com, r0, r1, x)
    if kind is EpsilonModel.ONLINE:
        raise ValueError(
            "model 'online' has no fixed value: it is learned while the object rolls "
            "(controllers.epsilon_online.OnlineEpsilon)"
        )
    if cache is None or key is None:
        raise ValueError("model 'calibrated' needs cache and key")
    value = cache.get(key)
    if value is None:
        raise ValueError(
            f"epsilon for key {key!r} is not calibrated yet in {str(cache.path)!r}; "
            "measure it in the simulator and store it with EpsilonCache.put"
        )
    return value
