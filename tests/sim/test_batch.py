"""Tests of flycast_analysis.sim.simulate_batch: every cast of a batch against simulate_cast."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

import flycast_analysis.sim._batch as batch_front
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, SimulationError
from flycast_analysis.sim import (
    ArmParams,
    BatchResult,
    GaussianCast,
    RodParams,
    SampledTrajectory,
    cast_from_config,
    count_casts,
    record_casts,
    simulate_batch,
    simulate_cast,
    single_thread_batches,
    static_equilibrium,
)
from flycast_analysis.sim._batch_kernel import LANES, NARROW_LANES, batch_kernel

CFG = load_config()
ROD = RodParams.from_config(CFG["rod"])
ARM = ArmParams.from_config(CFG["arm"])
TABLE1 = cast_from_config(CFG, "table1")
FORWARD = cast_from_config(CFG, "forward")
BACK = cast_from_config(CFG, "back")
DT = 1e-3
DURATION = 1.2
#: Tip agreement with simulate_cast [m]: the batch kernel's sin, cos, exp and
#: normal CDF are its own (within a few ulp of libm's and scipy's), so the casts
#: agree to rounding, ~1e-14 m.
TIP_ATOL_M = 1e-12


def time_scaled(traj: SampledTrajectory, c: float) -> SampledTrajectory:
    """``traj`` played ``c`` times slower (the chain rule on the table)."""
    return SampledTrajectory(traj.t * c, traj.q, traj.qd / c, traj.qdd / c**2, name=f"x{c:g}")


class Wave:
    """A JointTrajectory of neither bundled type (the batch evaluates it on its grid)."""

    name = "wave"
    t_end_s = 0.7

    def evaluate(self, t):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0, self.t_end_s)
        w = 2 * np.pi / self.t_end_s
        amp = np.array([0.1, 0.3, 0.6])
        q = amp * (1 - np.cos(w * t[:, None])) + np.array([0.1, 0.9, 1.6])
        qd = amp * w * np.sin(w * t[:, None])
        qdd = amp * w * w * np.cos(w * t[:, None])
        return q, qd, qdd


def mixed_casts() -> tuple[list[RodParams], list]:
    """20 casts (more than one chunk of lanes): varied rods and every kind of trajectory."""
    fwd = SampledTrajectory.from_gaussian(FORWARD, DT)
    coarse = SampledTrajectory.from_gaussian(TABLE1, 1e-2)  # knots off the half-step grid
    late = SampledTrajectory(fwd.t + 0.0513, fwd.q, fwd.qd, fwd.qdd)  # holds its start first
    trajs = [
        TABLE1,
        FORWARD,
        BACK,
        fwd,
        coarse,
        time_scaled(fwd, 0.9),
        time_scaled(fwd, 1.1),
        Wave(),
        late,
    ]
    rods = [
        ROD,
        replace(ROD, stiffness=ROD.stiffness * 1.3),
        replace(ROD, stiffness=ROD.stiffness * 0.8, damping=ROD.damping * 3.0),
        replace(ROD, mass=ROD.mass * 1.2, inertia=ROD.inertia * 1.5),
        ROD.with_damping_scale(0.0),
    ]
    n = 20
    return [rods[i % len(rods)] for i in range(n)], [trajs[i % len(trajs)] for i in range(n)]


@pytest.fixture(scope="module")
def mixed():
    rods, trajs = mixed_casts()
    return rods, trajs, simulate_batch(rods, ARM, trajs, DT, DURATION, full=True)


class TestSimulateBatch:
    def test_equals_single_casts(self, mixed):
        rods, trajs, res = mixed
        assert isinstance(res, BatchResult)
        assert res.tip_x.shape == (20, 1201) and res.ok.all()
        for i, (rod, tr) in enumerate(zip(rods, trajs, strict=True)):
            ref = simulate_cast(rod, ARM, tr, DT, DURATION)
            np.testing.assert_allclose(res.tip_x[i], ref.tip_x, rtol=0, atol=TIP_ATOL_M)
            np.testing.assert_allclose(res.tip_y[i], ref.tip_y, rtol=0, atol=TIP_ATOL_M)
            np.testing.assert_allclose(res.wrist_x[i], ref.joint_x[:, 0], rtol=0, atol=1e-14)
            np.testing.assert_allclose(res.wrist_y[i], ref.joint_y[:, 0], rtol=0, atol=1e-14)

    def test_full_results(self, mixed):
        rods, trajs, res = mixed
        assert res.results is not None and len(res.results) == 20
        for i in (0, 3, 7):  # a Gaussian, a sampled and a generic trajectory
            ref = simulate_cast(rods[i], ARM, trajs[i], DT, DURATION)
            got = res.results[i]
            np.testing.assert_array_equal(got.t, ref.t)
            for name, atol in (
                ("theta", 1e-12),
                ("omega", 1e-9),
                ("joint_x", TIP_ATOL_M),
                ("joint_y", TIP_ATOL_M),
                ("elbow_x", 1e-14),
                ("elbow_y", 1e-14),
                ("q", 1e-14),
                ("qd", 1e-12),
                ("qdd", 1e-9),
            ):
                np.testing.assert_allclose(getattr(got, name), getattr(ref, name), atol=atol)
            assert got.metadata == ref.metadata
            assert list(got.to_frame().columns) == list(ref.to_frame().columns)

    def test_relative_reading(self):
        arm = replace(ARM, angle_reading="relative")
        cast = GaussianCast(
            np.deg2rad([10, 50, 35]), np.deg2rad([20, 30, 35]), [0.36, 0.4, 0.48], [0.08] * 3, 0.8
        )
        trajs = [cast, SampledTrajectory.from_gaussian(cast, DT)]
        res = simulate_batch(ROD, arm, trajs, DT, 1.0)
        for i, tr in enumerate(trajs):
            ref = simulate_cast(ROD, arm, tr, DT, 1.0)
            np.testing.assert_allclose(res.tip_x[i], ref.tip_x, rtol=0, atol=TIP_ATOL_M)
            np.testing.assert_allclose(res.tip_y[i], ref.tip_y, rtol=0, atol=TIP_ATOL_M)

    def test_held_arm_stays_at_rest(self):
        """Known answer: a held arm and a rod in static equilibrium stay put."""
        q0 = np.deg2rad([10.0, 60.0, 95.0])
        held = SampledTrajectory(
            np.array([0.0, 1.0]), np.tile(q0, (2, 1)), np.zeros((2, 3)), np.zeros((2, 3))
        )
        res = simulate_batch([ROD, replace(ROD, stiffness=ROD.stiffness * 2)], ARM, held, DT, 0.5)
        for i, rod in enumerate((ROD, replace(ROD, stiffness=ROD.stiffness * 2))):
            theta = static_equilibrium(rod, q0[2])
            wrist = ARM.upper_arm_length * np.cos(q0[0]) + ARM.forearm_length * np.cos(q0[1])
            tip_x = wrist + rod.length @ np.cos(theta)
            np.testing.assert_allclose(res.tip_x[i], tip_x, rtol=0, atol=1e-12)

    def test_stride(self, mixed):
        rods, trajs, res = mixed
        strided = simulate_batch(rods[:5], ARM, trajs[:5], DT, DURATION, stride=7)
        assert strided.stride == 7 and strided.results is None
        np.testing.assert_allclose(strided.t, np.arange(0, 1201, 7) * DT, rtol=0, atol=1e-15)
        assert strided.tip_x.shape == (5, strided.t.size)
        np.testing.assert_array_equal(strided.tip_x, res.tip_x[:5, ::7])
        np.testing.assert_array_equal(strided.wrist_y, res.wrist_y[:5, ::7])

    def test_blown_up_cast(self):
        """An absurdly stiff rod at a large step blows up; the batch records it and goes on."""
        stiff = replace(ROD, stiffness=ROD.stiffness * 1e6)
        dt = 5e-3
        with pytest.raises(SimulationError, match="non-finite") as info:
            simulate_cast(stiff, ARM, FORWARD, dt, 1.0)
        single_step = int(re.search(r"step (\d+)", str(info.value)).group(1))
        res = simulate_batch([ROD, stiff, ROD], ARM, FORWARD, dt, 1.0, full=True)
        np.testing.assert_array_equal(res.ok, [True, False, True])
        k = int(res.failed_step[1])
        # caught at the first non-finite state, or earlier once an angle has blown up
        assert 1 <= k <= single_step
        assert res.failed_t_s[1] == pytest.approx(k * dt) and np.isnan(res.failed_t_s[0])
        assert np.all(np.isfinite(res.tip_x[1, :k])) and np.all(np.isnan(res.tip_x[1, k:]))
        assert np.all(np.isfinite(res.wrist_x[1]))
        assert res.results is not None and res.results[1] is None
        ref = simulate_cast(ROD, ARM, FORWARD, dt, 1.0)
        for i in (0, 2):
            np.testing.assert_allclose(res.tip_x[i], ref.tip_x, rtol=0, atol=TIP_ATOL_M)

    def test_same_bits_at_either_chunk_width(self, mixed, monkeypatch):
        """A narrow chunk computes each lane as a wide one does, to the bit."""
        rods, trajs, wide = mixed
        assert batch_front.chunk_width(20, True, 2) == LANES  # the fixture ran wide
        monkeypatch.setattr(batch_front, "chunk_width", lambda *args: NARROW_LANES)
        narrow = simulate_batch(rods, ARM, trajs, DT, DURATION, full=True)
        for name in ("tip_x", "tip_y", "wrist_x", "wrist_y", "failed_step"):
            np.testing.assert_array_equal(getattr(narrow, name), getattr(wide, name))
        assert narrow.results is not None and wide.results is not None
        for a, b in zip(narrow.results, wide.results, strict=True):
            np.testing.assert_array_equal(a.theta, b.theta)
            np.testing.assert_array_equal(a.omega, b.omega)

    def test_grouped_by_kind_in_the_callers_order(self):
        """The kernel runs the Gaussians first; every output comes back in the caller's order."""
        stiff = replace(ROD, stiffness=ROD.stiffness * 1e6)
        dt = 5e-3
        table = SampledTrajectory.from_gaussian(FORWARD, dt)
        rods = [ROD, stiff, ROD.with_damping_scale(2.0)]
        trajs = [table, FORWARD, BACK]
        res = simulate_batch(rods, ARM, trajs, dt, 1.0, full=True)
        np.testing.assert_array_equal(res.ok, [True, False, True])
        assert res.results is not None and res.results[1] is None
        for i in (0, 2):
            ref = simulate_cast(rods[i], ARM, trajs[i], dt, 1.0)
            np.testing.assert_allclose(res.tip_x[i], ref.tip_x, rtol=0, atol=TIP_ATOL_M)
            np.testing.assert_allclose(res.results[i].q, ref.q, rtol=0, atol=1e-14)
            np.testing.assert_allclose(res.wrist_y[i], ref.joint_y[:, 0], rtol=0, atol=1e-14)

    def test_no_equilibrium(self):
        """A rod too soft to hold its pose: failed_step 0 where simulate_cast raises."""
        soft = replace(ROD, stiffness=ROD.stiffness * 1e-3)
        cast = GaussianCast(
            np.array([0.0, 0.0, 1.0]), np.zeros(3) + 0.1, [0.3] * 3, [0.08] * 3, 0.8
        )
        with pytest.raises(SimulationError, match="static equilibrium did not converge"):
            simulate_cast(soft, ARM, cast, DT, 0.2)
        res = simulate_batch([soft, ROD], ARM, cast, DT, 0.2)
        np.testing.assert_array_equal(res.failed_step[0], 0)
        assert np.all(np.isnan(res.tip_x[0])) and res.ok[1]

    def test_broadcast(self):
        res = simulate_batch(ROD, ARM, [TABLE1, FORWARD], DT, 0.3)
        assert res.n_casts == 2
        res2 = simulate_batch([ROD, ROD], ARM, TABLE1, DT, 0.3)
        np.testing.assert_array_equal(res2.tip_x[0], res2.tip_x[1])
        np.testing.assert_array_equal(res2.tip_x[0], res.tip_x[0])
        one = simulate_batch(ROD, ARM, TABLE1, DT, 0.3)
        assert one.tip_x.shape == (1, 301) and one.duration_s == pytest.approx(0.3)

    def test_empty(self):
        with pytest.raises(ConfigError, match=r"trajs must hold at least one cast"):
            simulate_batch(ROD, ARM, [], DT, 1.0)
        with pytest.raises(ConfigError, match=r"rods must hold at least one cast"):
            simulate_batch([], ARM, TABLE1, DT, 1.0)

    @pytest.mark.parametrize(
        ("kwargs", "match"),
        [
            ({"dt_s": 0.0}, r"dt_s must be > 0, got 0\.0"),
            ({"dt_s": -1e-3}, r"dt_s must be > 0, got -0\.001"),
            ({"dt_s": float("nan")}, r"dt_s must be > 0, got nan"),
            ({"dt_s": True}, r"dt_s must be a number > 0, got True"),
            ({"duration_s": 0.0}, r"duration_s must be > 0, got 0\.0"),
            ({"duration_s": 1e-4}, r"duration_s \(0\.0001\) must be at least one step"),
            ({"stride": 0}, r"stride must be between 1 and the 1000 steps, got 0"),
            ({"stride": 1001}, r"stride must be between 1 and the 1000 steps, got 1001"),
            ({"stride": 2.0}, r"stride must be an integer >= 1, got 2\.0"),
        ],
        ids=[
            "dt-zero",
            "dt-negative",
            "dt-nan",
            "dt-bool",
            "duration-zero",
            "duration-short",
            "stride-zero",
            "stride-long",
            "stride-float",
        ],
    )
    def test_exceptions(self, kwargs, match):
        args = {"dt_s": DT, "duration_s": 1.0, **kwargs}
        with pytest.raises(ConfigError, match=match):
            simulate_batch(ROD, ARM, [TABLE1], **args)

    def test_bad_casts(self):
        three = RodParams(
            ROD.length[:3],
            ROD.com_from_base[:3],
            ROD.stiffness[:2],
            ROD.damping[:2],
            ROD.mass[:3],
            ROD.inertia[:3],
        )
        with pytest.raises(ConfigError, match=r"rods\[1\] has 3 links but rods\[0\] has 5"):
            simulate_batch([ROD, three], ARM, [TABLE1, TABLE1], DT, 1.0)
        with pytest.raises(ConfigError, match=r"got 2 rods and 3 trajectories"):
            simulate_batch([ROD, ROD], ARM, [TABLE1] * 3, DT, 1.0)
        with pytest.raises(ConfigError, match=r"rods\[1\] must be a RodParams, got dict"):
            simulate_batch([ROD, {}], ARM, [TABLE1, TABLE1], DT, 1.0)
        with pytest.raises(ConfigError, match=r"trajs\[0\] must be a JointTrajectory .* got int"):
            simulate_batch(ROD, ARM, [3], DT, 1.0)
        with pytest.raises(ConfigError, match=r"trajs must be a JointTrajectory or a sequence"):
            simulate_batch(ROD, ARM, "table1", DT, 1.0)
        with pytest.raises(ConfigError, match=r"arm must be an ArmParams, got NoneType"):
            simulate_batch(ROD, None, [TABLE1], DT, 1.0)


class TestDurations:
    """Casts of their own lengths in one batch: each read to its own end."""

    def test_each_cast_to_its_own_end(self):
        durations = [1.0, 1.5, 0.6]
        rods = [ROD, ROD.with_damping_scale(2.0), replace(ROD, stiffness=ROD.stiffness * 1.1)]
        trajs = [TABLE1, FORWARD, BACK]
        res = simulate_batch(rods, ARM, trajs, DT, durations, full=True)
        assert res.duration_s == pytest.approx(1.5)
        assert res.n_steps.tolist() == [1000, 1500, 600]
        assert res.t.size == 1501
        for c, (rod, tr, d) in enumerate(zip(rods, trajs, durations, strict=True)):
            ref = simulate_cast(rod, ARM, tr, DT, d)
            sim = res.results[c]
            assert (
                sim.t.size == ref.t.size
                and sim.metadata["duration_s"] == ref.metadata["duration_s"]
            )
            np.testing.assert_allclose(sim.tip_x, ref.tip_x, rtol=0, atol=TIP_ATOL_M)
            np.testing.assert_allclose(sim.tip_y, ref.tip_y, rtol=0, atol=TIP_ATOL_M)
            k = ref.t.size
            np.testing.assert_allclose(res.tip_x[c, :k], ref.tip_x, rtol=0, atol=TIP_ATOL_M)
            # nothing is read past a cast's own end
            assert np.isnan(res.tip_x[c, k:]).all() and np.isnan(res.wrist_y[c, k:]).all()

    def test_same_bits_whatever_the_batch(self):
        """A cast's lane does not depend on its neighbours or on how long the batch runs."""
        alone = simulate_batch(ROD, ARM, [TABLE1], DT, 1.0)
        mixed = simulate_batch(
            [ROD.with_damping_scale(3.0), ROD, ROD],
            ARM,
            [FORWARD, TABLE1, BACK],
            DT,
            [1.4, 1.0, 0.8],
        )
        np.testing.assert_array_equal(alone.tip_x[0], mixed.tip_x[1, :1001])
        np.testing.assert_array_equal(alone.tip_y[0], mixed.tip_y[1, :1001])

    def test_stride(self):
        res = simulate_batch(ROD, ARM, [TABLE1, TABLE1], DT, [1.0, 0.5], stride=10)
        assert res.t.size == 101
        assert np.isfinite(res.tip_x[1, :51]).all() and np.isnan(res.tip_x[1, 51:]).all()

    @pytest.mark.parametrize(
        "durations,match",
        [
            ([1.0], r"one number or one per cast \(2\), got 1 values"),
            ([1.0, 0.0], r"duration_s\[1\]: duration_s must be > 0, got 0.0"),
            ([1.0, "2"], r"duration_s\[1\] must be a number > 0, got '2'"),
            ([1.0, True], r"duration_s\[1\] must be a number > 0, got True"),
        ],
        ids=["length", "zero", "string", "bool"],
    )
    def test_exceptions(self, durations, match):
        with pytest.raises(ConfigError, match=match):
            simulate_batch(ROD, ARM, [TABLE1, TABLE1], DT, durations)


@pytest.mark.parametrize(
    "n_casts,threaded,threads,width",
    [
        (1, True, 2, NARROW_LANES),  # one narrow chunk: half the padding
        (16, True, 2, NARROW_LANES),  # one narrow chunk per thread, against one wide chunk
        (17, True, 2, LANES),  # two wide chunks in one round, against two rounds of narrow ones
        (32, True, 2, LANES),
        (256, True, 2, LANES),
        (16, True, 4, NARROW_LANES),
        (64, True, 4, LANES),
        (16, False, 2, LANES),  # one thread: the cheaper cast always
        (3, True, 1, LANES),
    ],
)
def test_chunk_width(n_casts, threaded, threads, width):
    assert batch_front.chunk_width(n_casts, threaded, threads) == width


def test_one_build_per_kernel_however_it_is_asked_for():
    """The builds are cached by value: a default and its spelled-out value are one kernel."""
    assert batch_kernel(5) is batch_kernel(5, True, LANES)
    assert batch_kernel(5, lanes=NARROW_LANES) is batch_kernel(5, True, NARROW_LANES)
    assert batch_kernel(5, lanes=NARROW_LANES) is not batch_kernel(5)
    with pytest.raises(ValueError, match="lanes must be 16 or 8, got 4"):
        batch_kernel(5, lanes=4)


class TestCountCasts:
    def test_counts(self):
        with count_casts() as outer:
            simulate_cast(ROD, ARM, TABLE1, DT, 0.5)
            with count_casts() as inner:
                simulate_batch(ROD, ARM, [TABLE1] * 3, DT, [0.5, 0.5, 1.0])
        assert inner.to_dict() == {
            "casts": 3, "single": 0, "batched": 3, "batches": 1, "steps": 2000
        }  # fmt: skip
        assert outer.casts == 4 and outer.single == 1 and outer.steps == 2500

    def test_record_casts(self):
        with count_casts() as c:
            record_casts(batched=5, batches=1, steps=10)
        assert c.batched == 5 and c.steps == 10
        record_casts(single=1)  # no count open: nothing to add to


def test_single_thread_batches_in_a_forked_worker():
    """A worker forked after the threaded kernel ran gets the same casts on one thread."""
    import multiprocessing as mp
    import sys

    if not sys.platform.startswith("linux"):
        pytest.skip("fork")
    ref = simulate_batch([ROD] * 20, ARM, [TABLE1] * 20, DT, 0.5)  # the threaded kernel
    with mp.get_context("fork").Pool(1, initializer=single_thread_batches) as pool:
        tip = pool.apply(_tip_end)
    assert tip == float(ref.tip_x[3, -1])


def _tip_end() -> float:
    return float(simulate_batch([ROD] * 20, ARM, [TABLE1] * 20, DT, 0.5).tip_x[3, -1])
