"""Tests of the static equilibrium and the linear modes (sim.modes)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from flycast_analysis.errors import SimulationError
from flycast_analysis.sim import (
    BaseMotion,
    Mode,
    RodParams,
    chain_coefficients,
    free_accelerations,
    linear_modes,
    modal_system,
    simulate_rod,
    static_equilibrium,
)


def _two_link(k=2.0, c=0.01):
    return RodParams(
        np.array([0.3, 0.5]),
        np.array([0.1, 0.2]),
        np.array([k]),
        np.array([c]),
        np.array([0.05, 0.02]),
        np.array([1e-4, 3e-4]),
    )


class TestStaticEquilibrium:
    @pytest.mark.parametrize("angle", [0.0, 0.7, -1.2], ids=["horizontal", "raised", "lowered"])
    def test_zero_acceleration(self, rod, angle):
        th = static_equilibrium(rod, angle)
        assert th[0] == angle
        acc = free_accelerations(rod, th, np.zeros(rod.n_links), 0.0, 0.0, 0.0)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)

    def test_horizontal_sags(self, rod):
        th = static_equilibrium(rod, 0.0)
        assert np.all(np.diff(th) < 0)  # each joint bends further down

    @pytest.mark.parametrize("angle", [np.pi / 2, -np.pi / 2], ids=["up", "down"])
    def test_vertical_is_straight(self, rod, angle):
        np.testing.assert_allclose(static_equilibrium(rod, angle), angle, atol=1e-12)

    def test_two_link_known_answer(self):
        """k theta = -S_2 g cos(theta), solved by bracketing."""
        rod = _two_link()
        S2 = chain_coefficients(rod)[1][1]
        expected = brentq(
            lambda t: rod.stiffness[0] * t + S2 * rod.gravity * np.cos(t), -1.5, 0, xtol=1e-16
        )
        np.testing.assert_allclose(static_equilibrium(rod, 0.0)[1], expected, rtol=1e-12)

    def test_exceptions(self, rod):
        with pytest.raises(SimulationError, match="handle_angle_rad must be finite, got nan"):
            static_equilibrium(rod, float("nan"))


def _identify(rod, idx, t_end, dt=1e-3, amplitude=1e-4):
    """Nonlinear free vibration from equilibrium + a small perturbation along mode ``idx``.

    Returns the eigenvalue identified from the simulated modal coordinate
    q(t) = w_idx . (theta_f - theta_f*, omega_f) (w the left eigenvector): for a
    linear response q = q0 exp(s t), so Re(s) is the slope of log|q| and Im(s)
    the slope of its unwrapped phase (least squares over the whole record).
    """
    _, _, left, th_eq = modal_system(rod, 0.0)
    m = rod.n_links - 1
    shape = np.array(linear_modes(rod, 0.0)[idx].shape)
    th0 = th_eq + amplitude * shape  # released from rest along the (real) mode shape
    n_steps = round(t_end / dt)
    tr = simulate_rod(rod, BaseMotion.held(n_steps, dt), th0, np.zeros(rod.n_links))
    z = np.hstack([tr.theta[:, 1:] - th_eq[1:], tr.omega[:, 1:]])
    q = z @ left[idx].T
    A = np.column_stack([tr.t, np.ones_like(tr.t)])
    re = np.linalg.lstsq(A, np.log(np.abs(q)), rcond=None)[0][0]
    im = np.linalg.lstsq(A, np.unwrap(np.angle(q)), rcond=None)[0][0]
    # the other modes stay small in the response: the perturbation really is modal
    other = np.abs(z @ left[[i for i in range(m) if i != idx]].T).max()
    assert other < 0.2 * np.abs(q).max()
    return complex(re, im)


class TestLinearModes:
    def test_two_link_known_answer(self):
        rod = _two_link()
        th = static_equilibrium(rod, 0.0)[1]
        S2 = chain_coefficients(rod)[1][1]
        J = 3e-4 + 0.02 * 0.2**2  # inertia about J_1
        K = rod.stiffness[0] - S2 * rod.gravity * np.sin(th)  # geometric stiffness from gravity
        (mode,) = linear_modes(rod)
        np.testing.assert_allclose(mode.omega_n_rad_s, np.sqrt(K / J), rtol=1e-12)
        np.testing.assert_allclose(mode.zeta, rod.damping[0] / (2 * np.sqrt(K * J)), rtol=1e-12)
        np.testing.assert_allclose(mode.f_n_hz, mode.omega_n_rad_s / (2 * np.pi))
        assert mode.shape == (0.0, 1.0)

    def test_gravity_softens_upright(self, rod):
        """Held upright gravity lowers every frequency; hanging raises it."""
        up, flat, down = (linear_modes(rod, a) for a in (np.pi / 2, 0.0, -np.pi / 2))
        for u, f, d in zip(up, flat, down, strict=True):
            assert u.f_n_hz < f.f_n_hz < d.f_n_hz

    def test_table1_rod(self, rod):
        modes = linear_modes(rod)
        assert len(modes) == 4
        assert [m.f_n_hz for m in modes] == sorted(m.f_n_hz for m in modes)
        assert 1.5 < modes[0].f_n_hz < 2.2  # first mode ~1.8 Hz
        assert all(0 < m.zeta < 0.2 for m in modes)
        assert all(len(m.shape) == 5 and m.shape[0] == 0.0 and max(m.shape) == 1.0 for m in modes)
        d = modes[0].to_dict()
        assert set(d) == {"f_n_hz", "zeta", "omega_n_rad_s", "shape"} and isinstance(
            d["shape"], list
        )

    @pytest.mark.parametrize(("idx", "t_end"), [(0, 5.0), (1, 2.0)], ids=["mode1", "mode2"])
    def test_matches_nonlinear_free_vibration(self, rod, idx, t_end):
        """Frequency within 0.1 %, damping ratio within 2 % of the simulated response."""
        mode = linear_modes(rod)[idx]
        s = _identify(rod, idx, t_end)
        np.testing.assert_allclose(abs(s), mode.omega_n_rad_s, rtol=1e-3)
        np.testing.assert_allclose(-s.real / abs(s), mode.zeta, rtol=2e-2)

    def test_tip_fit_mode1(self, rod):
        """Independent of the eigenvectors: a damped-sinusoid fit to the tip's vertical motion."""
        from scipy.optimize import curve_fit

        mode = linear_modes(rod)[0]
        _, right, _, th_eq = modal_system(rod, 0.0)
        m = rod.n_links - 1
        z0 = 1e-4 * (right[:, 0] / np.abs(right[:m, 0]).max()).real  # pure mode 1 state
        th0 = th_eq + np.concatenate([[0.0], z0[:m]])
        om0 = np.concatenate([[0.0], z0[m:]])
        tr = simulate_rod(rod, BaseMotion.held(5000, 1e-3), th0, om0)
        tip_y = np.sin(tr.theta) @ rod.length
        tip_eq = np.sin(th_eq) @ rod.length

        def model(t, a, b, wn, zeta):
            wd = wn * np.sqrt(1 - zeta**2)
            return np.exp(-zeta * wn * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))

        p, _ = curve_fit(
            model, tr.t, (tip_y - tip_eq) / 1e-4, p0=[1.0, 0.0, mode.omega_n_rad_s * 1.01, 0.01]
        )
        np.testing.assert_allclose(p[2], mode.omega_n_rad_s, rtol=1e-3)
        np.testing.assert_allclose(p[3], mode.zeta, rtol=2e-2)

    def test_unstable_upright(self):
        soft = _two_link(k=0.01)
        with pytest.raises(SimulationError, match="statically unstable"):
            linear_modes(soft, np.pi / 2)

    def test_mode_dataclass(self):
        m = Mode(1.0, 0.1, 2 * np.pi, (0.0, 1.0))
        with pytest.raises(AttributeError):
            m.zeta = 0.2  # type: ignore[misc]
