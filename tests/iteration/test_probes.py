"""Time-scaled probes: a file played slower or faster on the lab's own rod."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flycast_analysis.analysis import measure_sim
from flycast_analysis.config import load_config
from flycast_analysis.errors import ShapingError
from flycast_analysis.iteration import PROBES, probe_scale, stiffness_scale_for, time_scaled
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


class TestTimeScaled:
    @pytest.mark.parametrize("c", [0.9, 1.1])
    def test_is_the_chain_rule(self, cfg, c: float) -> None:
        cast = cast_from_config(cfg, "table1")
        probe = time_scaled(cast, c)
        t = np.linspace(0.05, float(cast.t_end_s) - 0.05, 37)
        q, qd, qdd = cast.evaluate(t)
        pq, pqd, pqdd = probe.evaluate(c * t)
        np.testing.assert_allclose(pq, q, atol=1e-9)
        np.testing.assert_allclose(pqd, qd / c, atol=1e-7 * np.max(np.abs(qd)))
        np.testing.assert_allclose(pqdd, qdd / c**2, atol=1e-6 * np.max(np.abs(qdd)))

    @pytest.mark.parametrize("c", [0.9, 1.1])
    def test_is_on_the_controller_grid(self, cfg, c: float) -> None:
        """A probe is a robot file like any other: rows every dt, from 0 past c t_end."""
        probe = time_scaled(cast_from_config(cfg, "forward"), c, 1e-3)
        np.testing.assert_allclose(np.diff(probe.t), 1e-3, rtol=0, atol=1e-12)
        assert probe.t[0] == 0.0
        assert probe.t[-1] >= c * 0.8 - 1e-12
        assert probe.t[-1] < c * 0.8 + 1e-3

    @pytest.mark.parametrize("c", [0.0, -1.0, math.nan, math.inf])
    def test_refuses_a_bad_factor(self, cfg, c: float) -> None:
        with pytest.raises(ShapingError, match="time scale c"):
            time_scaled(cast_from_config(cfg, "table1"), c)


class TestProbeScale:
    def test_the_band(self) -> None:
        assert probe_scale("probe_slow", 0.1) == pytest.approx(1.1)
        assert probe_scale("probe_fast", 0.1) == pytest.approx(0.9)
        assert probe_scale("repeat", 0.1) == 1.0
        assert PROBES == ("probe_slow", "probe_fast")

    def test_unknown_purpose(self) -> None:
        with pytest.raises(ShapingError, match="purpose"):
            probe_scale("probe_medium", 0.1)


def test_a_probe_behaves_like_a_rod_off_by_the_band(cfg) -> None:
    """Known answer (the time-scaling argument of the module): the nominal cast played 1.1x slower
    rings at the nominal rod's frequency in its own time, i.e. like a rod whose first mode is 10 %
    higher played at speed. Measured: the free-decay frequencies agree within 1 %."""
    rod = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    cast = cast_from_config(cfg, "table1")
    c = 1.1
    probe = simulate_cast(rod, arm, time_scaled(cast, c), 1e-3, 4.0)
    m_probe = measure_sim(probe, c * cast.t_end_s, sysid_method="free")
    handle = float(cast.evaluate(np.array([cast.t_end_s]))[0][0, 2])  # absolute reading: the wrist
    k = stiffness_scale_for(rod, c - 1.0, handle)
    stiff = simulate_cast(replace(rod, stiffness=rod.stiffness * k), arm, cast, 1e-3, 4.0)
    m_stiff = measure_sim(stiff, cast.t_end_s, sysid_method="free")
    assert m_probe.fit is not None and m_stiff.fit is not None
    # the probe's frequency in the probe's time is the nominal's; times c it is the stiff rod's
    assert c * m_probe.fit.f_d_hz == pytest.approx(m_stiff.fit.f_d_hz, rel=0.01)
