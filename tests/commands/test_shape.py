"""``flycast shape`` (one step of the lab's loop) and ``flycast check-trajectory``.

The takes are the package's own synthetic lab (``flycast pipeline make-takes``),
analysed as a lab's (``flycast pipeline analyze-batch``); each command is run as a
user runs it, through :func:`flycast_analysis.cli.main`.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flycast_analysis.cli import main
from flycast_analysis.io import COLUMNS, read_trajectory_csv
from flycast_analysis.iteration import trial_seed

TAKES = (
    "forward_iter0_1",
    "forward_iter0_2",
    "forward_iter0_probe_slow",
    "forward_iter0_probe_fast",
)


def _run(*args: str) -> int:
    return main([str(a) for a in args])


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    """Iteration 0's files, its four synthetic takes analysed, and iteration 1 designed."""
    d = tmp_path_factory.mktemp("shape")
    traj = d / "trajectories"
    traj.mkdir()
    it0 = traj / "forward_iter0.csv"
    assert _run("shape", "--cast", "forward", "--iteration", "0", "-o", it0) == 0
    takes = d / "takes"
    takes.mkdir()
    args = ["pipeline", "make-takes", "--out-dir", takes]
    for t in TAKES:
        played = (
            it0 if t.endswith(("_1", "_2")) else traj / f"forward_iter0_{t.split('_iter0_')[1]}.csv"
        )
        args += ["--take", t, played, trial_seed(7, t)]
    assert _run(*args) == 0
    an = d / "analysis"
    an.mkdir()
    csvs = [takes / f"{t}.csv" for t in TAKES]
    assert _run("pipeline", "analyze-batch", *csvs, "--out-dir", an, "--track-dir", an) == 0
    it1 = traj / "forward_iter1.csv"
    step = [
        "shape", "--cast", "forward", "--iteration", "1", "-o", it1,
        "--takes", *[an / f"{t}.json" for t in TAKES],
        "--tracks", *[an / f"{t}.parquet" for t in TAKES],
        "--history", it0,
    ]  # fmt: skip
    assert _run(*step) == 0
    return {"dir": d, "it0": it0, "it1": it1, "an": an, "step": step}


class TestShape:
    def test_iteration_0_is_the_commanded_cast_and_its_probes(self, loop) -> None:
        it0 = loop["it0"]
        t, q, _qd, _qdd, side = read_trajectory_csv(it0)
        assert side["loop"]["kind"] == "commanded"
        assert side["loop"]["source"] == {"kind": "preset", "cast": "forward"}
        assert np.allclose(np.diff(t), 1e-3)
        for probe, c in (("probe_slow", 1.1), ("probe_fast", 0.9)):
            tp, qp, *_, sp = read_trajectory_csv(it0.with_name(f"forward_iter0_{probe}.csv"))
            assert sp["time_scale"] == pytest.approx(c)
            assert tp[-1] == pytest.approx(c * t[-1], abs=1e-3)
            np.testing.assert_allclose(qp[-1], q[-1], atol=1e-9)

    def test_iteration_1_is_designed_from_the_takes(self, loop) -> None:
        t, q, qd, _qdd, side = read_trajectory_csv(loop["it1"])
        rec = side["loop"]
        assert rec["update"] == "twin" and rec["kind"] == "design" and rec["base_iteration"] == 0
        assert sorted(rec["takes_used"]["0"]) == sorted(TAKES)
        assert rec["takes_excluded"] == {}
        cal = rec["twin"]["calibration"]
        assert cal["n_tracks"] == 4 and cal["rms_m"] < cal["rms_start_m"]
        # the cast before the RSP is the commanded cast's, row for row
        _t0, q0, *_ = read_trajectory_csv(loop["it0"])
        before = t < rec["twin"]["t_s"] - 1e-3
        np.testing.assert_array_equal(q[before], q0[: before.sum()])
        # the file ends at rest, and passes the check as written
        assert np.abs(qd[-1]).max() < np.radians(0.5)
        assert _run("check-trajectory", loop["it1"]) == 0

    def test_json_prints_the_sidecar(self, loop, capsys, tmp_path) -> None:
        out = tmp_path / "it1.csv"
        step = [a if a != loop["it1"] else out for a in loop["step"]]
        assert _run(*step, "--json") == 0
        rec = json.loads(capsys.readouterr().out)
        assert rec == json.loads(out.with_suffix(".json").read_text())
        assert rec["iteration"] == 1 and rec["loop"]["twin"]["calibration"]["n_tracks"] == 4

    def test_a_refused_step_leaves_no_robot_file(self, loop, tmp_path, capsys) -> None:
        cfg = tmp_path / "tight.yaml"
        cfg.write_text("loop:\n  twin:\n    calibration_max_rms_m: 0.000001\n")
        out = tmp_path / "forward_iter1.csv"
        step = [a if a != loop["it1"] else out for a in loop["step"]] + ["--config", cfg]
        assert _run(*step) == 1
        assert "calibration refused" in capsys.readouterr().err
        assert not out.exists()
        assert _run(*step, "--record-refusal") == 0
        side = json.loads(out.with_suffix(".json").read_text())
        assert side["status"] == "refused" and "calibration refused" in side["refused"]
        assert out.read_text().startswith("# refused:")
        assert _run("check-trajectory", out) == 1
        assert "not a robot file" in capsys.readouterr().err

    def test_history_must_hold_every_iteration_before(self, loop, tmp_path, capsys) -> None:
        step = [a for a in loop["step"] if a != loop["it0"]]
        step[step.index("--iteration") + 1] = "2"
        step[step.index("-o") + 1] = tmp_path / "x.csv"
        assert _run(*step, "--history", loop["it0"]) == 1
        assert "--history needs the 2 files of iterations 0 ... 1" in capsys.readouterr().err

    def test_a_take_needs_its_track(self, loop, tmp_path, capsys) -> None:
        step = list(loop["step"])
        i = step.index("--tracks")
        del step[i + 1]
        step[step.index("-o") + 1] = tmp_path / "x.csv"
        assert _run(*step) == 1
        assert "no track given for take" in capsys.readouterr().err


def _table(path):
    lines = path.read_text().splitlines()
    return lines[0], np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def _write_table(path, header, table):
    body = "\n".join(",".join(f"{v:.9g}" for v in row) for row in table)
    path.write_text(header + "\n" + body + "\n")


AW = COLUMNS.index("alpha_w_rad_s2")
OW = COLUMNS.index("omega_w_rad_s")


@pytest.fixture(scope="module")
def iter3(loop):
    """A good robot file (iteration 1 of the loop above) and the default config (None)."""
    return loop["it1"], None


class TestHandBroken:
    """Each hand-broken copy of a good iteration-3 file is refused, in one line naming all."""

    @pytest.mark.parametrize(
        "case,match",
        [
            ("cut500", r"row 500 \(t = 0\.499 s\): wrist velocity [-\d.]+ deg/s at the last row, "
                       r"not at rest \(\|velocity\| < 0\.5 deg/s"),
            ("start-mid", r"row 1 \(t = 0\.4 s\): \w+ velocity [-\d.]+ deg/s at the first row, "
                          r"not at rest \(\|velocity\| < 0\.5 deg/s"),
            ("spike600", r"row 401 \(t = 0\.4 s\): wrist jerk \(acceleration step / h\) "
                         r"[-\d.e+]+ deg/s\^3 is beyond the limit \+-1e\+06 deg/s\^3"),
            ("sign-flip", r"row \d+ \(t = [\d.]+ s\): wrist acceleration [-\d.]+ deg/s\^2 "
                          r"disagrees with the central difference of the velocity column, "
                          r"[-\d.]+ deg/s\^2 \(tolerance 500 deg/s\^2\)"),
            ("zero", r"wrist acceleration 0 deg/s\^2 disagrees with the central difference"),
            ("acc-step", r"row 40\d \(t = 0\.40\d s\): wrist velocity changed by [-\d.]+ deg/s "
                         r"since row 1, the acceleration column integrates to [-\d.]+ deg/s "
                         r"\(tolerance 1 deg/s\)"),
            ("ends-moving", r"row \d+ \(t = [\d.]+ s\): wrist velocity 2\.86479 deg/s at the last "
                            r"row, not at rest"),
            ("starts-moving", r"row 1 \(t = 0 s\): wrist velocity 2\.86479 deg/s at the first row"),
        ],
    )  # fmt: skip
    def test_refused(self, iter3, tmp_path, case, match, capsys):
        out, _cfg = iter3
        header, tab = _table(out)
        if case == "cut500":
            tab = tab[:500]
        elif case == "start-mid":
            tab = tab[400:]
        elif case == "spike600":
            tab[400, AW] += 600.0  # [rad/s^2] at one row
        elif case == "sign-flip":
            tab[:, AW] *= -1
        elif case == "zero":
            tab[:, AW] = 0.0
        elif case == "acc-step":
            tab[400:600, AW] += 5.0  # [rad/s^2] on rows 401-600, velocity unchanged
        elif case == "ends-moving":
            tab[-1, OW] = 0.05  # [rad/s]: 2.9 deg/s, inside every continuity bound
        else:
            tab[0, OW] = 0.05
        broken = tmp_path / f"{case}.csv"
        _write_table(broken, header, tab)
        capsys.readouterr()
        assert main(["check-trajectory", str(broken)]) == 1
        err = capsys.readouterr().err
        assert re.search(match, err), err
        assert all(line.startswith(f"{broken}: row ") for line in err.splitlines())

    def test_good_copy_passes(self, iter3, tmp_path, capsys):
        """The rewriting itself breaks nothing: an unchanged copy is OK."""
        out, _cfg = iter3
        copy = tmp_path / "copy.csv"
        _write_table(copy, *_table(out))
        assert main(["check-trajectory", str(copy)]) == 0
        assert "last row max |velocity|" in capsys.readouterr().out


def _tampered_step(loop, tmp_path, key: str, value, takes=("forward_iter0_1",)):
    """The iteration-1 step with the analysis JSONs of ``takes`` given ``key`` = ``value``."""
    an = tmp_path / "analysis"
    an.mkdir(exist_ok=True)
    for t in TAKES:
        record = json.loads((loop["an"] / f"{t}.json").read_text())
        if t in takes:
            record[key] = value
        (an / f"{t}.json").write_text(json.dumps(record))
    out = tmp_path / "forward_iter1.csv"
    step = [a if a != loop["it1"] else out for a in loop["step"]]
    step = [an / a.name if str(a).startswith(str(loop["an"])) and a.suffix == ".json" else a
            for a in step]  # fmt: skip
    return step, out


#: The analysis fields a take of the loop is made of (the events, the identified model).
READ_KEYS = (
    "rsp_time_s",
    "arm_stop_time_s",
    "peak_to_peak_m",
    "omega_n_rad_s",
    "zeta",
    "delta0",
    "delta_dot0",
    "L2_m",
)
#: Values no analysis writes for those fields.
NOT_A_NUMBER = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=20),
    st.lists(st.floats(allow_nan=False), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
    st.sampled_from([float("nan"), float("inf"), -float("inf")]),
)


class TestTamperedAnalysis:
    """An analysis JSON edited by hand or by a tool: the take is left out, with the reason.

    One bad take does not spoil the step (the other repeat designs it, and the
    sidecar names the take left out and why); with every repeat bad the step is
    refused, in one line, and no robot file is written.
    """

    @pytest.mark.parametrize(
        ("key", "value", "match"),
        [
            ("rsp_time_s", True, r"rsp_time_s must be a finite number, got True"),
            ("omega_n_rad_s", "11.3", r"omega_n_rad_s must be a finite number, got '11\.3'"),
            ("zeta", float("nan"), r"zeta must be a finite number, got nan"),
            ("peak_to_peak_m", None, r"peak_to_peak_m must be a finite number, got None"),
            ("rsp_time_s", 99.0, r"rsp_time_s 99 s is [\d.]+ s on its file's clock, outside the "
                                 r"commanded motion"),
        ],
        ids=["rsp-true", "omega-string", "zeta-nan", "p2p-missing", "rsp-outside"],
    )  # fmt: skip
    def test_one_bad_take_is_left_out_with_its_reason(self, loop, tmp_path, key, value, match):
        step, out = _tampered_step(loop, tmp_path, key, value)
        assert _run(*step) == 0
        excluded = json.loads(out.with_suffix(".json").read_text())["loop"]["takes_excluded"]
        assert list(excluded) == ["forward_iter0_1"], excluded
        assert re.search(match, excluded["forward_iter0_1"]), excluded

    @settings(max_examples=25, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
    @given(key=st.sampled_from(READ_KEYS), value=NOT_A_NUMBER)
    def test_every_repeat_bad_refuses_the_step(self, loop, tmp_path, capsys, key, value):
        step, out = _tampered_step(loop, tmp_path, key, value, takes=TAKES[:2])
        out.unlink(missing_ok=True)
        capsys.readouterr()
        assert _run(*step) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        # the refusal names the takes left out and why
        assert "left out: forward_iter0_1: " in err and f"{key} must be a finite number" in err, err
        assert not out.exists()
