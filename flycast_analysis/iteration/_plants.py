"""Plants: what plays a robot file and measures the take (the lab, or the simulator playing it).

The lab's own plant is the rig: its takes reach the loop through the
workflow (analysis JSON and track per take, :func:`~._take.take_from_analysis`).
:class:`SimulatorPlant` is the bundled simulator playing the lab: each take
is one simulated cast on the plant's rod, optionally with a seeded
trial-to-trial perturbation of the rod (a real rig's variation), measured
either directly on the simulation (:func:`~flycast_analysis.analysis.measure_sim`)
or, with ``via_motive``, through a synthetic Motive export and the same
analysis a lab take gets. :meth:`SimulatorPlant.play_many` plays an
iteration's takes (its repeats and probes) as one batch of casts
(:func:`~flycast_analysis.sim.simulate_batch`), each the same take
:meth:`~SimulatorPlant.play` makes.
"""

from __future__ import annotations

import hashlib
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..analysis import measure_sim
from ..errors import FlycastError, SimulationError
from ..sim import ArmParams, JointTrajectory, RodParams, SimResult, simulate_batch, simulate_cast
from ._engine import TakeRequest
from ._take import Take, take_from_analysis, take_from_simulation


def take_seed(seed: int, name: str) -> int:
    """A seed per take, stable across runs and platforms (SHA-256 of ``seed/name``)."""
    return int.from_bytes(hashlib.sha256(f"{int(seed)}/{name}".encode()).digest()[:4], "big")


def jittered_rod(rod: RodParams, frac: float, seed: int) -> RodParams:
    """``rod`` with every k, c and m (with I) scaled by a seeded factor in [1 - frac, 1 + frac]."""
    if frac == 0:
        return rod
    rng = np.random.default_rng(seed)

    def f(n: int) -> np.ndarray:
        return 1.0 + frac * rng.uniform(-1.0, 1.0, size=n)

    fk, fc, fm = f(rod.stiffness.size), f(rod.damping.size), f(rod.mass.size)
    return replace(
        rod,
        stiffness=rod.stiffness * fk,
        damping=rod.damping * fc,
        mass=rod.mass * fm,
        inertia=rod.inertia * fm,
    )


@dataclass
class SimulatorPlant:
    """The simulator playing the lab (module docstring).

    Attributes
    ----------
    rod, arm : RodParams, ArmParams
        The plant's rod (the "real" one) and arm.
    dt_s : float
        Simulator step [s].
    duration_s : float
        Least record length [s]; each take records at least ``after_end_s`` past
        its file's end.
    after_end_s : float
        Record after the file's end [s] (the window and the free decay).
    window_s : float
        Peak-to-peak window W from the arm stop [s].
    sysid_method, sysid_rate_hz, fit_start, fit_window_s, x0_source
        The identification of each take (:func:`~flycast_analysis.analysis.measure_sim`).
    jitter_frac : float
        Half-width of the per-take relative perturbation of k, c, m [1] (0: none).
    seed : int
        Base seed of the perturbations (and the marker noise with ``via_motive``).
    via_motive : bool
        Export each take as a Motive CSV (``noise_mm``, 120 Hz) and analyse it as
        a lab take is analysed, instead of measuring the simulation directly.
    noise_mm : float
        Marker noise with ``via_motive`` [mm].
    batch_always : bool
        :meth:`play_many` plays even a lone take on the batch kernel (else
        :meth:`play` plays it: a batch of one cast gains nothing). For a study
        of many loops whose groups may hold one loop: its numbers then do not
        depend on how its loops are grouped (the two kernels agree to ~1e-15 m,
        not to the bit).
    casts_played : int
        Takes simulated so far.
    """

    rod: RodParams
    arm: ArmParams
    dt_s: float = 1e-3
    duration_s: float = 2.0
    after_end_s: float = 2.5
    window_s: float = 1.2
    sysid_method: str | None = "free"
    sysid_rate_hz: float | None = 120.0
    fit_start: str = "rsp"
    fit_window_s: float | None = None
    x0_source: str = "measured"
    jitter_frac: float = 0.0
    seed: int = 0
    via_motive: bool = False
    noise_mm: float = 0.1
    batch_always: bool = False
    casts_played: int = 0

    def without_identification(self) -> SimulatorPlant:
        """This plant measuring its takes without the model (peak-to-peak, RSP, arm stop only).

        Via Motive a take is analysed as a lab's is, identification included.
        """
        return self if self.via_motive else replace(self, sysid_method=None)

    def rod_of(self, name: str) -> RodParams:
        """The rod take ``name`` is played on (the plant's, jittered by its own seed)."""
        return jittered_rod(self.rod, self.jitter_frac, take_seed(self.seed, name))

    def duration_of(self, trajectory: JointTrajectory) -> float:
        """The record of a take of ``trajectory`` [s] (module docstring)."""
        return max(self.duration_s, float(trajectory.t_end_s) + self.after_end_s)

    def play(self, trajectory: JointTrajectory, *, name: str, purpose: str) -> Take:
        """One take of ``trajectory``: simulated, then measured (module docstring)."""
        rod = self.rod_of(name)
        duration = self.duration_of(trajectory)
        sim = simulate_cast(rod, self.arm, trajectory, dt_s=self.dt_s, duration_s=duration)
        self.casts_played += 1
        return self._measure(sim, trajectory, name, purpose)

    def play_many(self, requests: Sequence[TakeRequest]) -> list[Take | FlycastError]:
        """The takes ``(trajectory, name, purpose)``, simulated in one batch, measured in order.

        Each take is the one :meth:`play` makes (to the simulator's rounding; a
        single request is played by :meth:`play` itself);
        a take that cannot be made gives the error :meth:`play` would raise
        (a :class:`~flycast_analysis.errors.SimulationError` for a cast that
        fails, an ``EventNotFound`` for one whose rod never straightens, ...).
        """
        if len(requests) == 1 and not self.batch_always:
            # one cast gains nothing from a batch (its SIMD chunk of 16 lanes costs
            # about two single casts): played as play plays it, to the bit
            traj, name, purpose = requests[0]
            try:
                return [self.play(traj, name=name, purpose=purpose)]
            except FlycastError as exc:
                return [exc]
        if not requests:
            return []
        trajs = [tr for tr, _, _ in requests]
        batch = simulate_batch(
            [self.rod_of(name) for _, name, _ in requests], self.arm, trajs,
            dt_s=self.dt_s, duration_s=[self.duration_of(tr) for tr in trajs], full=True,
        )  # fmt: skip
        assert batch.results is not None
        out: list[Take | FlycastError] = []
        for c, (traj, name, purpose) in enumerate(requests):
            sim = batch.results[c]
            self.casts_played += 1
            if sim is None:
                out.append(SimulationError(str(batch.failure(c))))
                continue
            try:
                out.append(self._measure(sim, traj, name, purpose))
            except FlycastError as exc:
                out.append(exc)
        return out

    def _measure(
        self, sim: SimResult, trajectory: JointTrajectory, name: str, purpose: str
    ) -> Take:
        if self.via_motive:
            return self._via_motive(sim, trajectory, name, purpose)
        meas = measure_sim(
            sim,
            trajectory.t_end_s,
            sysid_method=self.sysid_method,
            window_s=self.window_s,
            sysid_rate_hz=self.sysid_rate_hz,
            fit_start=self.fit_start,
            fit_window_s=self.fit_window_s,
        )
        return take_from_simulation(sim, meas, name=name, purpose=purpose, x0_source=self.x0_source)

    def _via_motive(
        self, sim: object, trajectory: JointTrajectory, name: str, purpose: str
    ) -> Take:
        from ..analysis import AnalysisSettings, analyze_file
        from ..io import export_motive_csv

        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / f"{name}.csv"
            export_motive_csv(
                sim.to_frame(),  # type: ignore[attr-defined]
                path,
                noise_mm=self.noise_mm,
                seed=take_seed(self.seed + 1, name),
                meta=sim.metadata,  # type: ignore[attr-defined]
                take_name=name,
            )
            a = analyze_file(
                path,
                settings=AnalysisSettings(method=self.sysid_method, window_s=self.window_s),  # type: ignore[arg-type]
            )
        return take_from_analysis(
            a.to_dict(),
            a.track or {},
            purpose=purpose,
            trajectory=trajectory,
            arm=self.arm,
            source=name,
        )
