"""Tests of the rod equations of motion and the integrators (sim.dynamics, sim.integrate)."""

from __future__ import annotations

import numpy as np
import pytest
from closed_form_cast import cast_base, cast_base_fn

from flycast_analysis.errors import SimulationError
from flycast_analysis.sim import (
    BaseMotion,
    RodParams,
    RodTrajectory,
    chain_coefficients,
    free_accelerations,
    free_accelerations_kernel,
    mechanical_energy,
    simulate_rod,
    simulate_rod_batch,
    simulate_rod_reference,
    static_equilibrium,
)


def _bent(rod):
    """Released from rest with 0.3 rad of bend spread evenly over the joints, handle horizontal."""
    return np.linspace(0.0, 0.3, rod.n_links), np.zeros(rod.n_links)


def _tip(rod, traj, base):
    x, y = traj.joint_positions(rod, base)
    return x[:, -1], y[:, -1]


class TestChainCoefficients:
    def test_closed_form(self, rod):
        A, S = chain_coefficients(rod)
        m, ln, lL = rod.mass, rod.length, rod.com_from_base
        n = rod.n_links
        beyond = np.array([m[k + 1 :].sum() for k in range(n)])
        S_closed = m * lL + ln * beyond
        np.testing.assert_allclose(S, S_closed, rtol=1e-14)
        for i in range(n):
            np.testing.assert_allclose(
                A[i, i], m[i] * lL[i] ** 2 + ln[i] ** 2 * beyond[i], rtol=1e-14
            )
            for j in range(i + 1, n):
                np.testing.assert_allclose(A[i, j], ln[i] * S_closed[j], rtol=1e-14)
                assert A[j, i] == A[i, j]


class TestFreeAccelerations:
    def test_kernel_matches_numpy_twin(self, rod):
        A, S = chain_coefficients(rod)
        n = rod.n_links
        rng = np.random.default_rng(1)
        M, rhs, sn, cs = np.empty((n - 1, n - 1)), np.empty(n - 1), np.empty(n), np.empty(n)
        for _ in range(20):
            th, om = rng.normal(size=n) * 2, rng.normal(size=n) * 5
            ax, ay, al = rng.normal(size=3) * 20
            free_accelerations_kernel(
                th,
                om,
                ax,
                ay,
                al,
                A,
                S,
                rod.inertia,
                rod.stiffness,
                rod.damping,
                rod.gravity,
                M,
                rhs,
                sn,
                cs,
            )
            np.testing.assert_allclose(
                rhs, free_accelerations(rod, th, om, ax, ay, al), rtol=1e-11, atol=1e-9
            )

    def test_rest_at_equilibrium(self, rod):
        th = static_equilibrium(rod, 0.3)
        acc = free_accelerations(rod, th, np.zeros(rod.n_links), 0.0, 0.0, 0.0)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)

    def test_free_fall_rigid(self, rod):
        """Falling freely with J_0 (a = -g) and no bend: no relative acceleration."""
        th = np.zeros(rod.n_links)
        acc = free_accelerations(rod, th, th, 0.0, -rod.gravity, 0.0)
        np.testing.assert_allclose(acc, 0.0, atol=1e-12)

    def test_pendulum(self):
        """Two links, no spring, handle fixed: link 2 is a compound pendulum about J_1."""
        rod = RodParams(
            np.array([0.3, 0.5]),
            np.array([0.1, 0.2]),
            np.array([0.0]),
            np.array([0.0]),
            np.array([0.05, 0.02]),
            np.array([1e-4, 3e-4]),
        )
        th2 = 0.4
        acc = free_accelerations(rod, np.array([0.0, th2]), np.zeros(2), 0.0, 0.0, 0.0)
        expected = -0.02 * rod.gravity * 0.2 * np.cos(th2) / (3e-4 + 0.02 * 0.2**2)
        np.testing.assert_allclose(acc, [expected], rtol=1e-12)


class TestSimulateRod:
    def _drift(self, rod, dt):
        rod0 = rod.with_damping_scale(0.0)
        th0, om0 = _bent(rod)
        base = BaseMotion.held(round(5.0 / dt), dt)
        E = mechanical_energy(rod0, simulate_rod(rod0, base, th0, om0), base)
        eq = np.tile(static_equilibrium(rod, 0.0), (2, 1))
        E_eq = mechanical_energy(
            rod0, RodTrajectory(np.zeros(2), eq, np.zeros((2, 5))), BaseMotion.held(1, dt)
        )[0]
        return np.max(np.abs(E - E[0])), E[0] - E_eq

    def test_energy_drift(self, rod):
        """Damping off, handle held: drift < 0.5 % of the released energy over 5 s at 1 ms.

        The drift is normalised by the energy above the static equilibrium (the
        vibration energy), which is stricter than by E itself. Measured: 3e-4 %.
        """
        drift, released = self._drift(rod, 1e-3)
        assert released > 0.05  # a large deflection: 0.3 rad of bend
        assert drift / released < 5e-3

    def test_energy_drift_order(self, rod):
        """max|E - E0| over 5 s falls at ~5th order as dt halves (2, 1, 0.5 ms).

        RK4's local error is O(dt^5), but on the energy of near-harmonic motion
        its leading term cancels over a period (|R(i w h)|^2 = 1 - (w h)^6/72), so
        the secular energy drift over a fixed time is O(dt^5). Measured order:
        4.96, 4.99. The 4th-order *state* error is checked in test_state_error_order.
        """
        drifts = [self._drift(rod, dt)[0] for dt in (2e-3, 1e-3, 5e-4)]
        orders = np.log2(np.array(drifts[:-1]) / np.array(drifts[1:]))
        assert np.all((orders > 3.5) & (orders < 5.5)), orders

    def test_state_error_order(self, rod, cast):
        """Tip error vs the reference over a 1 s cast falls at 4th order (dt = 4, 2, 1 ms)."""
        th0, om0 = cast[1], cast[2]
        errs = []
        for dt in (4e-3, 2e-3, 1e-3):
            base = cast_base(1.0, dt)
            ref = simulate_rod_reference(
                rod, cast_base_fn, 1.0, th0, om0, rtol=1e-11, atol=1e-13, t_eval=base.t
            )
            tr = simulate_rod(rod, base, th0, om0)
            (x, y), (xr, yr) = _tip(rod, tr, base), _tip(rod, ref, base)
            errs.append(np.max(np.hypot(x - xr, y - yr)))
        # least-squares slope of log(err) against log(dt) over the three steps
        order = np.polyfit(np.log([4e-3, 2e-3, 1e-3]), np.log(errs), 1)[0]
        assert 3.5 < order < 4.5, (errs, order)  # measured 3.87 (pairwise 4.16, 3.58)

    def test_against_reference(self, rod, cast):
        """RK4 at 1 ms vs DOP853 at rtol 1e-9 over the 2 s cast: tip within 0.1 mm.

        Measured: 5 µm.
        """
        base, th0, om0 = cast
        tr = simulate_rod(rod, base, th0, om0)
        ref = simulate_rod_reference(rod, cast_base_fn, 2.0, th0, om0, t_eval=base.t)
        (x, y), (xr, yr) = _tip(rod, tr, base), _tip(rod, ref, base)
        assert np.ptp(y) > 2.0  # the tip really travels
        assert np.max(np.hypot(x - xr, y - yr)) < 1e-4

    def test_static_rod_stays(self, rod):
        th0 = static_equilibrium(rod, 0.0)
        tr = simulate_rod(rod, BaseMotion.held(200, 1e-3), th0, np.zeros(5))
        np.testing.assert_allclose(tr.theta, np.broadcast_to(th0, tr.theta.shape), atol=1e-10)

    def test_shapes(self, rod):
        base = BaseMotion.held(10, 1e-3, theta=0.2)
        tr = simulate_rod(rod, base, np.full(5, 0.2), np.zeros(5))
        assert tr.theta.shape == tr.omega.shape == (11, 5)
        np.testing.assert_allclose(tr.t, np.arange(11) * 1e-3)
        np.testing.assert_array_equal(tr.theta[:, 0], 0.2)

    @pytest.mark.parametrize(
        ("theta0", "omega0", "match"),
        [
            (np.zeros(4), np.zeros(5), r"theta0 must have shape \(5,\)"),
            (np.zeros(5), np.zeros((5, 1)), r"omega0 must have shape \(5,\)"),
            (np.array([0, np.nan, 0, 0, 0]), np.zeros(5), "theta0 must be finite"),
            (np.array([0.1, 0, 0, 0, 0]), np.zeros(5), r"theta0\[0\] = 0.1 must equal"),
        ],
        ids=["short-theta0", "2d-omega0", "nan", "handle-mismatch"],
    )
    def test_exceptions(self, rod, theta0, omega0, match):
        with pytest.raises(SimulationError, match=match):
            simulate_rod(rod, BaseMotion.held(10, 1e-3), theta0, omega0)

    def test_non_finite_state(self, rod):
        """A step far beyond RK4's stability limit blows up and says when."""
        th0, om0 = _bent(rod)
        with pytest.raises(SimulationError, match="non-finite at t = "):
            simulate_rod(rod, BaseMotion.held(5000, 0.05), th0, om0)


class TestSimulateRodBatch:
    def test_matches_single(self, rod, cast):
        base, th0, om0 = cast
        short = BaseMotion.held(300, 1e-3)
        bent, zero = _bent(rod)
        out = simulate_rod_batch(rod, [base, short], np.stack([th0, bent]), np.stack([om0, zero]))
        for tr, (b, t0, w0) in zip(out, [(base, th0, om0), (short, bent, zero)], strict=True):
            single = simulate_rod(rod, b, t0, w0)
            np.testing.assert_allclose(tr.theta, single.theta, rtol=0, atol=1e-12)
            np.testing.assert_allclose(tr.t, single.t)

    def test_empty(self, rod):
        assert simulate_rod_batch(rod, [], np.zeros(5), np.zeros(5)) == []

    def test_exceptions(self, rod):
        with pytest.raises(SimulationError, match=r"theta0 must have shape \(5,\) or \(2, 5\)"):
            simulate_rod_batch(rod, [BaseMotion.held(3, 1e-3)] * 2, np.zeros((3, 5)), np.zeros(5))
        with pytest.raises(SimulationError, match=r"bases\[0\] must be a BaseMotion"):
            simulate_rod_batch(rod, ["x"], np.zeros(5), np.zeros(5))


class TestSimulateRodReference:
    def test_held_static(self, rod):
        th0 = static_equilibrium(rod, 0.0)
        ref = simulate_rod_reference(
            rod,
            lambda t: (0.0, 0.0, 0.0, 0.0, 0.0),
            0.5,
            th0,
            np.zeros(5),
            t_eval=np.linspace(0, 0.5, 6),
        )
        np.testing.assert_allclose(ref.theta, np.broadcast_to(th0, (6, 5)), atol=1e-9)


class TestBaseMotion:
    def test_held(self):
        b = BaseMotion.held(4, 1e-3, x=1.0, y=2.0, theta=0.5)
        assert b.n_steps == 4 and b.x.size == 9
        assert np.all(b.y == 2.0) and np.all(b.theta == 0.5) and np.all(b.alpha == 0.0)

    def test_sample_grid(self):
        b = cast_base(1.0, 1e-3)
        assert b.n_steps == 1000
        # sample k is at t = k dt/2: the rate integrates to the angle (trapezoid on the fine grid)
        np.testing.assert_allclose(
            np.trapezoid(b.omega, dx=5e-4), b.theta[-1] - b.theta[0], rtol=1e-6
        )

    @pytest.mark.parametrize(
        ("change", "match"),
        [
            ({"ax": np.zeros(7)}, r"BaseMotion.ax has 7 samples but BaseMotion.x has 9"),
            ({"theta": np.array([0, np.inf, 0, 0, 0, 0, 0, 0, 0.0])}, r"theta\[1\] is not finite"),
            ({"omega": np.zeros((9, 1))}, "BaseMotion.omega must be 1-D"),
            ({"dt_s": 0.0}, "dt_s must be a finite number > 0, got 0.0"),
        ],
        ids=["mismatched", "inf", "2d", "dt0"],
    )
    def test_exceptions(self, change, match):
        fields = {
            k: np.zeros(9) for k in ("x", "y", "vx", "vy", "ax", "ay", "theta", "omega", "alpha")
        }
        fields["dt_s"] = 1e-3
        fields.update(change)
        with pytest.raises(SimulationError, match=match):
            BaseMotion(**fields)

    def test_even_length(self):
        with pytest.raises(SimulationError, match="2N\\+1 >= 3 samples"):
            BaseMotion(1e-3, *[np.zeros(4)] * 9)


class TestMechanicalEnergy:
    def test_translating_rigid_rod(self, rod):
        """A straight horizontal rod moving at (1, 2) m/s, J_0 at y = 0.5 m."""
        z = np.zeros(3)
        base = BaseMotion(1e-3, z, z + 0.5, z + 1.0, z + 2.0, z, z, z, z, z)
        tr = RodTrajectory(np.zeros(2), np.zeros((2, 5)), np.zeros((2, 5)))
        E = mechanical_energy(rod, tr, base)
        np.testing.assert_allclose(
            E, 0.5 * rod.mass.sum() * 5.0 + rod.mass.sum() * rod.gravity * 0.5
        )

    def test_bent_spring(self, rod):
        base = BaseMotion.held(1, 1e-3)
        th = np.array([[0.0, 0.1, 0.1, 0.1, 0.1]] * 2)
        E = mechanical_energy(rod, RodTrajectory(np.zeros(2), th, np.zeros((2, 5))), base)
        _, S = chain_coefficients(rod)
        np.testing.assert_allclose(
            E, 0.5 * rod.stiffness[0] * 0.01 + rod.gravity * (S[1:] @ np.sin(th[0, 1:])), rtol=1e-12
        )


class TestJointPositions:
    def test_straight_rod(self, rod):
        base = BaseMotion.held(1, 1e-3, x=0.2, y=-0.1, theta=np.pi / 2)
        tr = RodTrajectory(np.zeros(2), np.full((2, 5), np.pi / 2), np.zeros((2, 5)))
        x, y = tr.joint_positions(rod, base)
        assert x.shape == (2, 6)
        np.testing.assert_allclose(x, 0.2, atol=1e-15)
        np.testing.assert_allclose(y[:, -1], -0.1 + rod.total_length)

    def test_mismatched_base(self, rod):
        tr = RodTrajectory(np.zeros(2), np.zeros((2, 5)), np.zeros((2, 5)))
        with pytest.raises(SimulationError, match="2 samples but the base motion has 4"):
            tr.joint_positions(rod, BaseMotion.held(3, 1e-3))
