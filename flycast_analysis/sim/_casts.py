"""Cast trajectories of the arm: the paper's Gaussian velocity profile, and sampled tables.

A cast trajectory gives the commanded arm angles q = (theta_s, theta_e,
theta_w) [rad], in the arm's configured reading (see
:mod:`flycast_analysis.sim`), and their first two time derivatives, at any
time t [s] from the cast start. Two kinds implement the
:class:`JointTrajectory` protocol:

* :class:`GaussianCast`: the Gaussian joint-velocity profile of section 2
  (eq. 1), evaluated in closed form. The named presets live in the ``casts``
  section of the config (``table1``: the simulated lifting cast of section 5.1
  and Table 1; ``forward``: the experimental cast of section 6.1; ``back``: our
  reading of the section 6.1 back cast, see :func:`list_casts`).
* :class:`SampledTrajectory`: a table of (t, q, qd, qdd), as a shaped
  trajectory is, evaluated by piecewise quintic Hermite interpolation.

After its end a trajectory holds its final angles (rates and accelerations 0);
before its start it holds its first angles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from .._validate import require_keys
from ..errors import ConfigError, TrajectoryError
from ..io import COLUMNS, read_trajectory_csv

_CAST_KEYS = ("theta0_deg", "theta_scale_deg", "t_end_s", "mu_frac", "sigma_frac")

#: Columns of a sampled-trajectory CSV (the robot-trajectory format of
#: :mod:`flycast_analysis.io`, which reads and writes it).
TRAJECTORY_CSV_COLUMNS: tuple[str, ...] = COLUMNS

Triple = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


@runtime_checkable
class JointTrajectory(Protocol):
    """What the simulator needs of a cast: angles, rates and accelerations in time.

    An implementation may also have ``to_dict() -> dict`` (JSON-able kind and
    parameters); the simulator stores it in the result metadata if present.
    """

    @property
    def name(self) -> str:
        """A label for provenance (the preset name, or ``sampled``)."""
        ...

    @property
    def t_end_s(self) -> float:
        """When the arm stops moving [s]; afterwards it holds its final angles."""
        ...

    def evaluate(self, t: ArrayLike) -> Triple:
        """(q [rad], qd [rad/s], qdd [rad/s²]), each shape (len(t), 3), at times ``t`` [s]."""
        ...


def _vec3(value: Any, key: str) -> NDArray[np.float64]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ConfigError(f"{key} must be a list of 3 numbers (s, e, w), got {value!r}")
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be a list of 3 numbers (s, e, w), got {value!r}") from None
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{key} must be finite, got {value!r}")
    return out


@dataclass(frozen=True)
class GaussianCast:
    """The Gaussian joint-velocity cast of section 2, in closed form.

    Attributes
    ----------
    theta0 : ndarray, shape (3,)
        Initial angles theta_i(0) [rad] (in the arm's reading).
    theta_scale : ndarray, shape (3,)
        Rotation of each angle theta_i,scale [rad] (negative: the other way).
    mu : ndarray, shape (3,)
        Times of peak velocity mu_i [s].
    sigma : ndarray, shape (3,)
        Widths of the velocity pulses sigma_i [s], > 0.
    t_end : float
        End of the cast t_end [s]; the arm holds its angles afterwards.
    name : str
        Preset name (provenance only).

    Notes
    -----
    With z_i = (t - mu_i) / sigma_i and Phi the standard normal CDF, for
    0 <= t <= t_end:

    * qd_i = theta_scale_i / (sqrt(2 pi) sigma_i) exp(-z_i^2 / 2)   (eq. 1)
    * q_i = theta0_i + theta_scale_i (Phi(z_i) - Phi(-mu_i / sigma_i))
    * qdd_i = -qd_i (t - mu_i) / sigma_i^2

    so q_i(0) = theta0_i exactly. Two consequences of the Gaussian tails:

    * The rotation reached at t_end is
      theta_scale_i (Phi((t_end - mu_i)/sigma_i) - Phi(-mu_i/sigma_i)), not
      exactly theta_scale_i; with the presets (mu <= 0.6 t_end, sigma =
      0.1 t_end) it is within a relative 1e-4 of theta_scale_i.
    * qd_i(t_end) is not exactly 0 (with sigma = 0.1 t_end and mu_w = 0.6 t_end,
      exp(-8) = 3.4e-4 of the peak rate). For t > t_end the arm holds
      q(t_end) with qd = qdd = 0, so the arm stop is a tiny velocity step.
      Likewise qd(0) is not exactly 0 (exp(-(mu/sigma)^2/2) of the peak;
      4e-5 for mu = 0.45 t_end); before t = 0 the arm holds theta0.
    """

    theta0: NDArray[np.float64]
    theta_scale: NDArray[np.float64]
    mu: NDArray[np.float64]
    sigma: NDArray[np.float64]
    t_end: float
    name: str = "gaussian"

    def __post_init__(self) -> None:
        for field in ("theta0", "theta_scale", "mu", "sigma"):
            a = np.asarray(getattr(self, field), dtype=np.float64)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise TrajectoryError(f"GaussianCast.{field} must be 3 finite numbers, got {a!r}")
            object.__setattr__(self, field, a)
        if np.any(self.sigma <= 0):
            raise TrajectoryError(f"GaussianCast.sigma must be > 0, got {self.sigma!r}")
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise TrajectoryError(f"GaussianCast.t_end must be > 0, got {self.t_end!r}")

    @property
    def t_end_s(self) -> float:
        """End of the cast [s]."""
        return float(self.t_end)

    @classmethod
    def from_config(
        cls, entry: Mapping[str, Any], key: str, name: str | None = None
    ) -> GaussianCast:
        """Build from one ``casts.<name>`` config entry (degrees, fractions of t_end).

        Parameters
        ----------
        entry : mapping
            Keys ``theta0_deg``, ``theta_scale_deg`` [deg], ``t_end_s`` [s],
            ``mu_frac``, ``sigma_frac`` [fraction of t_end], each list of 3.
        key : str
            Dotted config key of the entry, for messages (``casts.table1``).
        name : str, optional
            Cast name; default: the last part of ``key``.

        Raises
        ------
        ConfigError
            Unknown or missing key, a list not of 3 numbers, t_end_s <= 0 or a
            sigma_frac <= 0; the message names the dotted key and the value.
        """
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{key} must be a mapping, got {entry!r:.60}")
        require_keys(entry, _CAST_KEYS, key)
        t_end = entry["t_end_s"]
        if (
            not isinstance(t_end, int | float)
            or isinstance(t_end, bool)
            or not (math.isfinite(t_end) and t_end > 0)
        ):
            raise ConfigError(f"{key}.t_end_s must be a number > 0, got {t_end!r}")
        theta0 = np.deg2rad(_vec3(entry["theta0_deg"], f"{key}.theta0_deg"))
        scale = np.deg2rad(_vec3(entry["theta_scale_deg"], f"{key}.theta_scale_deg"))
        mu_frac = _vec3(entry["mu_frac"], f"{key}.mu_frac")
        sigma_frac = _vec3(entry["sigma_frac"], f"{key}.sigma_frac")
        bad = np.flatnonzero(sigma_frac <= 0)
        if bad.size:
            i = int(bad[0])
            raise ConfigError(f"{key}.sigma_frac[{i}] must be > 0, got {entry['sigma_frac'][i]!r}")
        t_end = float(t_end)
        return cls(
            theta0=theta0,
            theta_scale=scale,
            mu=mu_frac * t_end,
            sigma=sigma_frac * t_end,
            t_end=t_end,
            name=name if name is not None else key.rsplit(".", 1)[-1],
        )

    def _raw(self, t: NDArray[np.float64]) -> Triple:
        tt = t[:, None]
        z = (tt - self.mu) / self.sigma
        qd = self.theta_scale / (math.sqrt(2.0 * math.pi) * self.sigma) * np.exp(-0.5 * z * z)
        q = self.theta0 + self.theta_scale * (ndtr(z) - ndtr(-self.mu / self.sigma))
        qdd = -qd * (tt - self.mu) / (self.sigma * self.sigma)
        return q, qd, qdd

    def evaluate(self, t: ArrayLike) -> Triple:
        """Angles [rad], rates [rad/s], accelerations [rad/s²] at ``t`` [s], each (len(t), 3).

        Before t = 0 the arm holds theta0; after t_end it holds q(t_end); in
        both holds qd = qdd = 0.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        tc = np.clip(t, 0.0, self.t_end)
        q, qd, qdd = self._raw(tc)
        hold = (t < 0.0) | (t > self.t_end)
        qd[hold] = 0.0
        qdd[hold] = 0.0
        return q, qd, qdd

    def total_rotation(self) -> NDArray[np.float64]:
        """q(t_end) - q(0) [rad], shape (3,) (slightly less than theta_scale; see Notes)."""
        return self.theta_scale * (
            ndtr((self.t_end - self.mu) / self.sigma) - ndtr(-self.mu / self.sigma)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able parameters (SI: rad, s)."""
        return {
            "kind": "gaussian",
            "name": self.name,
            "theta0_rad": self.theta0.tolist(),
            "theta_scale_rad": self.theta_scale.tolist(),
            "mu_s": self.mu.tolist(),
            "sigma_s": self.sigma.tolist(),
            "t_end_s": float(self.t_end),
        }


@dataclass(frozen=True)
class SampledTrajectory:
    """A joint trajectory given as a table, interpolated by piecewise quintic Hermite.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Knot times [s], strictly increasing, N >= 2.
    q, qd, qdd : ndarray, shape (N, 3)
        Angles [rad], rates [rad/s], accelerations [rad/s²] at the knots (in
        the arm's reading).
    name : str
        Label (provenance only), default ``sampled``.
    source : str, optional
        The file the table came from, if any.

    Notes
    -----
    On each interval [t_k, t_k+1] the quintic matching q, qd and qdd at both
    knots is used, so the interpolant is C2 and exact for quintics. Its error
    is bounded by max|q^(6)| h^6 / 46080 (h the knot spacing): for the
    Gaussian presets sampled at 1 kHz that is ~1e-15 rad, and ~1e-9 rad even at
    100 Hz. Before t[0] the first angles are held, after t[-1] the last ones,
    with qd = qdd = 0 (the arm stops; if the table ends moving, that is a
    velocity step).
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    name: str = "sampled"
    source: str | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryError(f"sampled trajectory needs >= 2 times, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise TrajectoryError(
                f"sampled trajectory time {int(np.flatnonzero(~np.isfinite(t))[0])} is not finite"
            )
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise TrajectoryError(
                f"sampled trajectory times must increase strictly: t[{i}] = {float(t[i])!r} "
                f"after t[{i - 1}] = {float(t[i - 1])!r}"
            )
        object.__setattr__(self, "t", t)
        for field in ("q", "qd", "qdd"):
            a = np.asarray(getattr(self, field), dtype=np.float64)
            if a.shape != (t.size, 3):
                raise TrajectoryError(
                    f"sampled trajectory {field} must have shape ({t.size}, 3), got {a.shape}"
                )
            nonfinite = np.argwhere(~np.isfinite(a))
            if nonfinite.size:
                r, c = nonfinite[0]
                raise TrajectoryError(
                    f"sampled trajectory {field}[{r}, {c}] is not finite: {float(a[r, c])!r}"
                )
            object.__setattr__(self, field, a)

    @property
    def t_end_s(self) -> float:
        """Last knot time [s]."""
        return float(self.t[-1])

    @classmethod
    def from_gaussian(cls, cast: GaussianCast, dt_s: float) -> SampledTrajectory:
        """Sample a :class:`GaussianCast` on [0, t_end] every ``dt_s`` [s] (plus t_end)."""
        n = math.floor(cast.t_end / dt_s + 1e-9)
        t: NDArray[np.float64] = np.arange(n + 1, dtype=np.float64) * dt_s
        if t[-1] < cast.t_end - 1e-12:
            t = np.append(t, cast.t_end)
        q, qd, qdd = cast._raw(t)
        return cls(t, q, qd, qdd, name=f"{cast.name}_sampled")

    @classmethod
    def from_csv(cls, path: str | Path) -> SampledTrajectory:
        """Read a trajectory CSV (columns :data:`TRAJECTORY_CSV_COLUMNS`).

        The format and its checks are those of
        :func:`flycast_analysis.io.read_trajectory_csv`; errors name
        the file, row and column.
        """
        t, q, qd, qdd, _ = read_trajectory_csv(path)
        try:
            return cls(t, q, qd, qdd, name="sampled", source=str(path))
        except TrajectoryError as exc:
            raise TrajectoryError(f"{path}: {exc}") from None

    @cached_property
    def _quintics(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each knot interval's width h (n-1,) [s] and quintic coefficients (6, n-1, 3).

        p(u) = sum_j c_j u^j on u = (t - t_k) / h, matching q, qd h and qdd h^2
        at both knots. Computed once per table, by the expressions a sample's
        evaluation would use, so the values are the same to the bit.
        (Coefficient-major, so a sample's gather is contiguous per coefficient:
        numpy on strided views is ~8x slower.)
        """
        h = (self.t[1:] - self.t[:-1])[:, None]
        p0, p1 = self.q[:-1], self.q[1:]
        v0, v1 = self.qd[:-1] * h, self.qd[1:] * h
        a0, a1 = self.qdd[:-1] * h * h, self.qdd[1:] * h * h
        coef = np.empty((6, h.size, 3))
        coef[0] = p0
        coef[1] = v0
        coef[2] = 0.5 * a0
        coef[3] = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
        coef[4] = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
        coef[5] = 6 * (p1 - p0) - 3 * (v0 + v1) - 0.5 * (a0 - a1)
        return h[:, 0], coef

    def evaluate(self, t: ArrayLike) -> Triple:
        """Angles [rad], rates [rad/s], accelerations [rad/s²] at ``t`` [s], each (len(t), 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        widths, coef = self._quintics
        hk = widths[k]
        u1 = np.clip((t - self.t[k]) / hk, 0.0, 1.0)
        # Horner in place on full (len(t), 3) operands from one np.take: each
        # numpy temporary of this size costs more (allocation, page faults)
        # than its arithmetic, and so do broadcasting a column and
        # fancy-indexing rows. Every step is one of the expressions
        #   q = c0 + u (c1 + u (c2 + u (c3 + u (c4 + u c5))))
        #   qd = (c1 + u (2 c2 + u (3 c3 + u (4 c4 + u 5 c5)))) / h
        #   qdd = (2 c2 + u (6 c3 + u (12 c4 + u 20 c5))) / h^2
        # in the same order (x + y == y + x and x y == y x exactly).
        c0, c1, c2, c3, c4, c5 = np.take(coef, k, axis=1)
        h = np.repeat(hk[:, None], 3, axis=1)
        u = np.repeat(u1[:, None], 3, axis=1)
        tmp = np.empty_like(u)

        def add(acc: NDArray[np.float64], scale: float, c: NDArray[np.float64]) -> None:
            if scale == 1:
                acc += c
            else:
                np.multiply(c, scale, out=tmp)
                acc += tmp

        def horner(acc: NDArray[np.float64], *terms: tuple[float, NDArray[np.float64]]) -> None:
            for scale, c in terms:  # acc = scale c + u acc
                acc *= u
                add(acc, scale, c)

        q = c5.copy()
        horner(q, (1, c4), (1, c3), (1, c2), (1, c1), (1, c0))
        qd = u * 5
        qd *= c5
        add(qd, 4, c4)
        horner(qd, (3, c3), (2, c2), (1, c1))
        qd /= h
        qdd = u * 20
        qdd *= c5
        add(qdd, 12, c4)
        horner(qdd, (6, c3), (2, c2))
        h *= h
        qdd /= h
        before, after = t < self.t[0], t > self.t[-1]
        q[before] = self.q[0]
        q[after] = self.q[-1]
        hold = before | after
        qd[hold] = 0.0
        qdd[hold] = 0.0
        return q, qd, qdd

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (the table itself is in the result's arm columns)."""
        return {
            "kind": "sampled",
            "name": self.name,
            "source": self.source,
            "n_samples": int(self.t.size),
            "t_start_s": float(self.t[0]),
            "t_end_s": float(self.t[-1]),
        }


def list_casts(cfg: Mapping[str, Any]) -> list[str]:
    """Names of the casts in ``cfg["casts"]``, sorted.

    The presets of the defaults are:

    * ``table1``: section 5.1 / Table 1, the simulated lifting cast: from the
      horizontal configuration theta(0) = [0, 0, 0] deg, theta_scale =
      [10, 30, 90] deg, t_end = 0.8 s, mu = [0.45, 0.50, 0.60] t_end.
    * ``forward``: section 6.1, theta(0) = [10, 60, 95] deg, theta_scale =
      [20, 30, 35] deg, t_end = 0.8 s, mu as Table 1.
    * ``back``: our reading of the section 6.1 back cast, which the paper does
      not spell out: the reverse swing between the same end angles, from
      [30, 90, 130] deg back to [10, 60, 95] deg (theta_scale = [-20, -30,
      -35] deg), with the same t_end and the same mu, i.e. the same
      proximal-to-distal order (shoulder first, wrist last) as every cast,
      rather than the time-reversed forward cast (which would lead with the
      wrist).

    sigma = 0.1 t_end for every preset is our choice (the paper gives none).
    """
    return sorted(cfg.get("casts", {}) or {})


def cast_from_config(cfg: Mapping[str, Any], name: str) -> GaussianCast:
    """The named cast of ``cfg["casts"]`` as a :class:`GaussianCast`.

    Raises
    ------
    ConfigError
        ``name`` is not a known cast (the message lists the known ones), or
        the entry is invalid (see :meth:`GaussianCast.from_config`).
    """
    casts = cfg.get("casts", {}) or {}
    if name not in casts:
        raise ConfigError(
            f"unknown cast {name!r} (known casts: {', '.join(list_casts(cfg)) or 'none'})"
        )
    return GaussianCast.from_config(casts[name], key=f"casts.{name}", name=name)
