"""Monte Carlo: one trajectory per method played on N rods drawn from a stated spread.

Where the robustness study (:mod:`._robustness`) moves one thing at a time (the
first mode by a few per cent, the damping by a factor), this study draws N
rods at once: each rod scales every joint stiffness by one factor, every
damper by another, every link's mass (with its inertia, so the link's radius
of gyration is kept) by a third, and every link's length (with its centre of
mass; its inertia by the square) by a fourth. The factor of a group is

* ``uniform``: 1 + r U(-1, 1), r = ``range_pct`` / 100 the half-width;
* ``normal``: 1 + r Z, r the standard deviation, Z a standard normal draw
  truncated to |Z| <= :data:`TRUNCATE_SD` (redrawn), so with r <= 30 % every
  factor is >= 0.1 and every parameter stays positive.

The draws are seeded (``seed``), group by group in the order of :data:`GROUPS`,
N values each, so a rod's factors depend only on the seed, its index and the
group's own distribution.

Every method's trajectory is designed once, on the nominal rod, as the
robustness study designs it: the robot's design (the study's robust design
iterated by ``studies.robust_iteration``, ``iterations`` times; the loop
engine's file), and the classic ZVD and EI input shapers tuned to the mode
identified from the nominal cast's free decay. Each is then played unchanged
on every rod, and so is the unshaped cast. The reduction of a method on a rod
is 1 - p2p(method, rod) / p2p(unshaped cast, rod) [%], p2p being the tip's
peak-to-peak over W from the arm stop, read off the simulated tip as the
robustness study reads it (:func:`~flycast_analysis.analysis.stop_peak_to_peak`;
the record is t_end + W + 0.5 s).

The casts run in batches (:func:`~flycast_analysis.sim.simulate_batch`), one
per trajectory and group of rods, on ``workers`` forked processes.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import sys
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import is_number
from ..analysis import chain_signals, measure_sim, stop_peak_to_peak
from ..errors import ConfigError, DataQualityWarning, FlycastError
from ..shaping import convolve_cast, shaper, trajectory_to_dict
from ..sim import (
    ArmParams,
    JointTrajectory,
    RodParams,
    base_motion_from_trajectory,
    count_casts,
    record_casts,
    simulate_batch,
    simulate_cast,
)
from ._study_settings import StudySettings

_F64 = NDArray[np.float64]

#: The parameter groups, in the order their factors are drawn.
GROUPS: tuple[str, ...] = ("stiffness", "damping", "mass", "length")
#: The distributions of a group's factor (module docstring).
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal")
#: Largest ``range_pct`` of each distribution [%]: a factor stays >= 0.1.
MAX_RANGE_PCT: dict[str, float] = {"uniform": 90.0, "normal": 30.0}
#: A normal draw is redrawn beyond this many standard deviations.
TRUNCATE_SD = 3.0
#: The methods played besides the unshaped cast, in the JSON's order.
METHODS: tuple[str, ...] = ("robot", "zvd", "ei")
#: Percentiles of the reduction reported [%].
PERCENTILES: tuple[int, ...] = (5, 10, 25, 50, 75, 90, 95)
#: Reductions whose share of the rods is reported [%] (the paper's 85 %, and 95 %).
THRESHOLDS_PCT: tuple[float, ...] = (85.0, 95.0)
#: Most rods a study may draw [count] (1000 take about 4000 casts).
MAX_RODS = 100_000
#: Record after a trajectory's end [s]: the window W plus the robustness study's 0.5 s.
EXTRA_S = 0.5
#: Rods per batch call (the batch kernel's 16 SIMD lanes).
GROUP_RODS = 16

_KEYS = ("n", "seed", "iterations", *GROUPS)
_SPREAD_KEYS = ("range_pct", "distribution")
_WORKER: dict[str, Any] = {}


@dataclass(frozen=True)
class Spread:
    """One group's spread: ``range_pct`` [%] (half-width or sd) and its distribution."""

    range_pct: float
    distribution: str

    def to_dict(self) -> dict[str, Any]:
        return {"range_pct": self.range_pct, "distribution": self.distribution}


@dataclass(frozen=True)
class MonteCarloSettings:
    """The ``studies.montecarlo`` config section.

    Attributes
    ----------
    n : int
        Rods drawn [count].
    seed : int
        Seed of the draws.
    iterations : int
        Iterations of the robot's loop whose file is played (>= 1).
    spreads : tuple of (str, Spread)
        Each group's spread, in the order of :data:`GROUPS`.
    """

    n: int = 1000
    seed: int = 0
    iterations: int = 1
    spreads: tuple[tuple[str, Spread], ...] = tuple((g, Spread(0.0, "uniform")) for g in GROUPS)

    def spread(self, group: str) -> Spread:
        return dict(self.spreads)[group]

    @classmethod
    def from_config(
        cls, sec: Mapping[str, Any], key: str = "studies.montecarlo", *, n: int | None = None
    ) -> MonteCarloSettings:
        """Validate the section (``n`` overrides its ``n``).

        Raises
        ------
        ConfigError
            A missing or unknown key, or a value out of its range; the message
            names the dotted key and the value.
        """
        if not isinstance(sec, Mapping):
            raise ConfigError(f"{key} must be a mapping, got {sec!r:.60}")
        unknown = sorted(set(sec) - set(_KEYS))
        if unknown:
            raise ConfigError(
                f"{key}: unknown key(s) {', '.join(unknown)} (known: {', '.join(_KEYS)})"
            )
        missing = [k for k in _KEYS if k not in sec]
        if missing:
            raise ConfigError(f"{key}: missing key(s) {', '.join(missing)}")
        rods = _integer(sec["n"] if n is None else n, f"{key}.n", 1, MAX_RODS)
        seed = _integer(sec["seed"], f"{key}.seed", 0, 2**63 - 1)
        iterations = _integer(sec["iterations"], f"{key}.iterations", 1, 50)
        spreads = []
        for group in GROUPS:
            g = sec[group]
            gk = f"{key}.{group}"
            if not isinstance(g, Mapping) or set(g) != set(_SPREAD_KEYS):
                raise ConfigError(
                    f"{gk} must be a mapping with the keys range_pct and distribution, got {g!r}"
                )
            dist = g["distribution"]
            if dist not in DISTRIBUTIONS:
                raise ConfigError(
                    f"{gk}.distribution must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}"
                )
            r = g["range_pct"]
            hi = MAX_RANGE_PCT[dist]
            if not is_number(r) or not (math.isfinite(r) and 0.0 <= r <= hi):
                what = "half-width" if dist == "uniform" else "standard deviation"
                raise ConfigError(
                    f"{gk}.range_pct (the {what} of a {dist} factor) must be a number in "
                    f"[0, {hi:g}] %, got {r!r}"
                )
            spreads.append((group, Spread(float(r), str(dist))))
        return cls(rods, seed, iterations, tuple(spreads))

    def to_dict(self) -> dict[str, Any]:
        return {
            "n": self.n,
            "seed": self.seed,
            "iterations": self.iterations,
            **{g: s.to_dict() for g, s in self.spreads},
            "factor": "one factor per group and rod; uniform: 1 + r U(-1, 1), r the half-width; "
            f"normal: 1 + r Z, r the sd, |Z| <= {TRUNCATE_SD:g} (redrawn)",
        }


def _integer(v: Any, key: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not is_number(v) or int(v) != v or not lo <= v <= hi:
        raise ConfigError(f"{key} must be an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def draw_scales(settings: MonteCarloSettings) -> _F64:
    """Each rod's factor per group, shape (n, len(GROUPS)) [1] (module docstring)."""
    rng = np.random.default_rng(settings.seed)
    out = np.empty((settings.n, len(GROUPS)))
    for j, (_, spread) in enumerate(settings.spreads):
        r = spread.range_pct / 100.0
        if spread.distribution == "uniform":
            z = rng.uniform(-1.0, 1.0, settings.n)
        else:
            z = rng.standard_normal(settings.n)
            bad = np.abs(z) > TRUNCATE_SD
            while bad.any():  # truncated: redrawn until inside
                z[bad] = rng.standard_normal(int(bad.sum()))
                bad = np.abs(z) > TRUNCATE_SD
        out[:, j] = 1.0 + r * z
    return out


def scaled_rod(rod: RodParams, scales: Sequence[float]) -> RodParams:
    """``rod`` with its groups scaled by ``scales`` (in the order of :data:`GROUPS`) [1].

    Mass scales each link's inertia with it; length scales its centre of mass
    with it and its inertia by the square (a longer link of the same mass).
    """
    k, c, m, length = (float(s) for s in scales)
    return replace(
        rod,
        stiffness=rod.stiffness * k,
        damping=rod.damping * c,
        mass=rod.mass * m,
        length=rod.length * length,
        com_from_base=rod.com_from_base * length,
        inertia=rod.inertia * m * length**2,
    )


@dataclass(frozen=True)
class MonteCarloStudy:
    """Every rod's peak-to-peak and reduction per method; :meth:`to_dict` is the JSON.

    Attributes
    ----------
    settings : MonteCarloSettings
    scales : ndarray, shape (n, 4)
        Each rod's factors, in the order of :data:`GROUPS` [1].
    baseline_m : ndarray, shape (n,)
        The unshaped cast's p2p on each rod [m] (NaN: not measured).
    peak_to_peak_m, reduction_pct : dict of str to ndarray, shape (n,)
        Each method's p2p [m] and reduction [%] per rod (NaN: not measured);
        a method without a trajectory is missing.
    nominal_rod : dict
        The same on the nominal rod (every factor 1): baseline and each method.
    casts : dict
        Casts simulated, all included (:class:`~flycast_analysis.sim.CastCount`).
    notes : list of str
    design : dict
        The trajectories played and how the robot's was made.
    identified : dict
        The nominal cast's identified mode (the shapers' tuning).
    study : dict
        The robot's study settings.
    trajectories : dict of str to JointTrajectory
        The files played: "nominal" (the unshaped cast) and each method's.
    """

    settings: MonteCarloSettings
    scales: _F64
    baseline_m: _F64
    peak_to_peak_m: dict[str, _F64]
    reduction_pct: dict[str, _F64]
    nominal_rod: dict[str, Any]
    casts: dict[str, int]
    notes: list[str]
    design: dict[str, Any]
    identified: dict[str, float]
    study: dict[str, Any]
    trajectories: dict[str, JointTrajectory]

    def summary(self, method: str) -> dict[str, Any]:
        """Percentiles, mean, min, max, shares above the thresholds and the worst rod [%]."""
        r = self.reduction_pct[method]
        ok = np.isfinite(r)
        out: dict[str, Any] = {"rods": int(ok.sum()), "rods_not_measured": int((~ok).sum())}
        if not ok.any():
            return out
        v = r[ok]
        out["percentiles_pct"] = {f"p{p}": float(np.percentile(v, p)) for p in PERCENTILES}
        out["mean_pct"] = float(np.mean(v))
        out["min_pct"] = float(np.min(v))
        out["max_pct"] = float(np.max(v))
        for thr in THRESHOLDS_PCT:
            out[f"fraction_above_{thr:g}_pct"] = float(np.mean(v > thr))
        worst = int(np.flatnonzero(ok)[np.argmin(v)])
        out["worst_rod"] = {
            "rod": worst,
            "scales": {g: float(self.scales[worst, j]) for j, g in enumerate(GROUPS)},
            "reduction_pct": float(r[worst]),
            "peak_to_peak_m": float(self.peak_to_peak_m[method][worst]),
            "baseline_peak_to_peak_m": float(self.baseline_m[worst]),
        }
        return out

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``flycast study montecarlo``."""
        b = self.baseline_m[np.isfinite(self.baseline_m)]
        baseline: dict[str, Any] = {"rods": int(b.size)}
        if b.size:
            baseline["percentiles_m"] = {f"p{p}": float(np.percentile(b, p)) for p in PERCENTILES}
            baseline["mean_m"] = float(np.mean(b))
            baseline["min_m"], baseline["max_m"] = float(b.min()), float(b.max())
        return {
            "study": "montecarlo",
            "n_rods": self.settings.n,
            "methods": {m: self.summary(m) for m in METHODS if m in self.reduction_pct},
            "baseline": baseline,
            "nominal_rod": self.nominal_rod,
            "casts_simulated": self.casts,
            "per_rod": {
                "scales": {g: self.scales[:, j].tolist() for j, g in enumerate(GROUPS)},
                "baseline_peak_to_peak_m": _list(self.baseline_m),
                "peak_to_peak_m": {m: _list(v) for m, v in self.peak_to_peak_m.items()},
                "reduction_pct": {m: _list(v) for m, v in self.reduction_pct.items()},
            },
            "design": self.design,
            "identified_mode": self.identified,
            "notes": self.notes,
            "settings": {
                "montecarlo": self.settings.to_dict(),
                "percentiles": list(PERCENTILES),
                "thresholds_pct": list(THRESHOLDS_PCT),
                "record": f"t_end + W + {EXTRA_S:g} s per trajectory",
                "reduction": "100 (1 - p2p(method, rod) / p2p(unshaped cast, rod)), p2p over W "
                "from the arm stop",
                "robot": self.study,
            },
        }


def _list(a: _F64) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in a]


# ------------------------------------------------------------------ the casts
def _duration(traj: JointTrajectory, window_s: float) -> float:
    """The record of a cast of ``traj`` [s]: t_end + W + EXTRA_S (the robustness study's)."""
    return float(traj.t_end_s) + window_s + EXTRA_S


def _handle_angles(
    rod: RodParams, arm: ArmParams, trajs: Sequence[JointTrajectory], dt_s: float, window_s: float
) -> list[_F64]:
    """Each trajectory's handle angle at the integration steps [rad]: prescribed by the arm's
    motion, the same for every rod (a simulation's theta_1, to the bit)."""
    return [
        base_motion_from_trajectory(arm, rod, tr, dt_s, _duration(tr, window_s)).theta[::2]
        for tr in trajs
    ]


def _rod_label(index: int) -> str:
    """Rod ``index`` of the study's list (0: the nominal rod, then the drawn rods from 0)."""
    return "the nominal rod" if index == 0 else f"rod {index - 1}"


def _measure_group(
    rods: Sequence[RodParams], arm: ArmParams, trajs: Sequence[JointTrajectory],
    handles: Sequence[_F64], dt_s: float, window_s: float, start: int = 0,
) -> tuple[_F64, list[str]]:  # fmt: skip
    """p2p [m] of every trajectory on every rod, shape (len(trajs), len(rods)), and why a cast
    could not be measured (NaN); the rods are the study's from index ``start`` on."""
    out = np.full((len(trajs), len(rods)), np.nan)
    notes: list[str] = []
    for i, (traj, handle) in enumerate(zip(trajs, handles, strict=True)):
        batch = simulate_batch(
            list(rods), arm, traj, dt_s=dt_s, duration_s=_duration(traj, window_s)
        )
        for c in range(len(rods)):
            if batch.failed_step[c] >= 0:
                notes.append(f"{traj.name} on {_rod_label(start + c)}: {batch.failure(c)}")
                continue
            sig = chain_signals(
                batch.t, handle, batch.wrist_x[c], batch.wrist_y[c], batch.tip_x[c], batch.tip_y[c]
            )
            try:
                out[i, c] = stop_peak_to_peak(sig, float(traj.t_end_s), window_s=window_s)[
                    0
                ].value_m
            except FlycastError as exc:
                notes.append(f"{traj.name} on {_rod_label(start + c)}: {exc}")
    return out, notes


def _init_worker(
    arm: ArmParams, trajs: Sequence[JointTrajectory], handles: Sequence[_F64], dt_s: float,
    window_s: float,
) -> None:  # fmt: skip
    from ..sim import single_thread_batches

    single_thread_batches()  # forked: the pool is the parallelism (GNU OpenMP must not run)
    _WORKER.update(arm=arm, trajs=trajs, handles=handles, dt_s=dt_s, window_s=window_s)


def _worker_group(
    task: tuple[int, list[RodParams]],
) -> tuple[int, _F64, list[str], dict[str, int]]:
    start, rods = task
    w = _WORKER
    with count_casts() as count:
        p2p, notes = _measure_group(
            rods, w["arm"], w["trajs"], w["handles"], w["dt_s"], w["window_s"], start
        )
    return start, p2p, notes, count.to_dict()


def _play_all(
    rods: Sequence[RodParams],
    arm: ArmParams,
    trajs: Sequence[JointTrajectory],
    dt_s: float,
    window_s: float,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> tuple[_F64, list[str]]:
    """p2p of every trajectory on every rod (len(trajs), len(rods)) [m], in groups of rods."""
    size = GROUP_RODS if workers > 1 else 4 * GROUP_RODS  # in-process: chunks for both cores
    tasks = [(s, list(rods[s : s + size])) for s in range(0, len(rods), size)]
    handles = _handle_angles(rods[0], arm, trajs, dt_s, window_s)
    out = np.full((len(trajs), len(rods)), np.nan)
    notes: list[str] = []
    results: Iterable[tuple[int, _F64, list[str], dict[str, int]]]
    pool = None
    if workers > 1 and len(tasks) > 1:
        ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        pool = ctx.Pool(
            int(workers), initializer=_init_worker, initargs=(arm, trajs, handles, dt_s, window_s)
        )
        results = pool.imap_unordered(_worker_group, tasks, chunksize=1)
    else:
        results = (
            (s, *_measure_group(group, arm, trajs, handles, dt_s, window_s, s), {})
            for s, group in tasks
        )
    done = 0
    try:
        for start, p2p, group_notes, casts in results:
            out[:, start : start + p2p.shape[1]] = p2p
            notes.extend(group_notes)
            if casts:
                record_casts(**{k: v for k, v in casts.items() if k != "casts"})
            done += p2p.shape[1]
            if progress is not None:
                progress(done, len(rods))
    finally:
        if pool is not None:
            if sys.exc_info()[0] is not None:
                pool.terminate()
            else:
                pool.close()
            pool.join()
    return out, notes


# ------------------------------------------------------------------ the study
def montecarlo_study(
    st_robot: StudySettings,
    settings: MonteCarloSettings,
    *,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> MonteCarloStudy:
    """Run the study (module docstring).

    Parameters
    ----------
    st_robot : StudySettings
        The robot's design: the study's robust design, free-decay
        identification and its ``robust_iteration`` (as ``flycast study
        robustness`` builds ``robust_n`` / ``twin_n``); its rod is the nominal rod.
    settings : MonteCarloSettings
    workers : int
        Processes the casts run on (1: this one).
    progress : callable, optional
        ``progress(done, total)`` as the rods are measured.

    Raises
    ------
    ConfigError
        ``workers`` < 1.
    FlycastError
        The unshaped cast on the nominal rod cannot be measured.
    """
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ConfigError(f"montecarlo: workers must be an integer >= 1, got {workers!r}")
    st = st_robot
    rod, arm, cast, W, dt = st.rod, st.arm, st.cast, st.window_s, st.dt_s
    notes: list[str] = []
    with count_casts() as count, warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        n_it = settings.iterations
        res = st.run(n_it, on_failure="stop")
        if res.stopped:
            notes.append(f"robot: {res.stopped}")
        recs = res.records
        trajs: dict[str, JointTrajectory] = {
            "nominal": cast,
            "robot": recs[min(n_it, len(recs) - 1)].trajectory,
        }
        if len(recs) - 1 < n_it:
            notes.append(
                f"robot: iteration {recs[-1].n} is the last accepted, played instead of {n_it}"
            )
        # the classic shapers, tuned to the nominal cast's free-decay mode (as the robustness study)
        sim0 = simulate_cast(rod, arm, cast, dt_s=dt, duration_s=cast.t_end_s + W + EXTRA_S)
        m0 = measure_sim(sim0, cast.t_end_s, sysid_method="free", window_s=W, sysid_rate_hz=120.0)
        ident: dict[str, float] = {}
        if m0.fit is None:
            notes.append(
                f"input shapers: the nominal cast's mode was not identified: {m0.fit_error}"
            )
        else:
            ident = {"f_n_hz": m0.fit.f_n_hz, "zeta": m0.fit.zeta, "f_d_hz": m0.fit.f_d_hz}
            for name in ("zvd", "ei"):
                A, ti = shaper(name, m0.fit.f_n_hz, m0.fit.zeta)
                trajs[name] = convolve_cast(cast, A, ti, dt, name=f"{cast.name}_{name}")
        names = list(trajs)
        scales = draw_scales(settings)
        # the nominal rod first (its reductions are the robustness study's nominal cells)
        rods = [rod] + [scaled_rod(rod, s) for s in scales]
        p2p, cast_notes = _play_all(
            rods, arm, [trajs[n] for n in names], dt, W, int(workers), progress
        )
        notes.extend(_summarise(cast_notes))
    if not math.isfinite(p2p[0, 0]):
        why = next((n for n in cast_notes if "the nominal rod" in n), "not measured")
        raise FlycastError(f"montecarlo: the unshaped cast cannot be measured: {why}")
    base = p2p[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        red = {
            n: np.where(base > 0, 100.0 * (1.0 - p2p[i] / base), np.nan)
            for i, n in enumerate(names)
            if n != "nominal"
        }
    pp = {n: p2p[i, 1:] for i, n in enumerate(names) if n != "nominal"}
    nominal_rod = {
        "baseline_peak_to_peak_m": float(base[0]),
        "peak_to_peak_m": {n: _num(p2p[i, 0]) for i, n in enumerate(names) if n != "nominal"},
        "reduction_pct": {n: _num(red[n][0]) for n in red},
    }
    design: dict[str, Any] = {
        "robot": {
            "update": st.update_name(),
            "iterations": n_it,
            "iteration_played": int(recs[min(n_it, len(recs) - 1)].n),
            "trajectory": trajectory_to_dict(trajs["robot"]),
        },
        **{n: {"trajectory": trajectory_to_dict(trajs[n])} for n in ("zvd", "ei") if n in trajs},
    }
    return MonteCarloStudy(
        settings=settings,
        scales=scales,
        baseline_m=base[1:].copy(),
        peak_to_peak_m=pp,
        reduction_pct={n: v[1:] for n, v in red.items()},
        nominal_rod=nominal_rod,
        casts=count.to_dict(),
        notes=notes,
        design=design,
        identified=ident,
        study=st.to_dict(),
        trajectories=trajs,
    )


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _summarise(notes: list[str], keep: int = 20) -> list[str]:
    """The first ``keep`` cast notes and how many more (1000 rods may fail alike)."""
    if len(notes) <= keep:
        return notes
    return [*notes[:keep], f"... and {len(notes) - keep} more casts not measured"]
