"""Takes without their tip marker, or without rod markers.

The default (``tracks.tip_fallback: refuse``) rejects a take with no marker
named like *tip* with a reason naming the markers found; ``farthest`` keeps
the heuristic but the chosen tip is a warning the tables (per trial, and on
the cast's summary rows) and the report show. The known answer: the take's
last marker, Rod:J3, is not the tip (0.3 m short of it), so the heuristic
gives a different amplitude from the one with the tip.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import paths
import pytest
from synthetic_takes import sim_like

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.io import export_motive_csv
from flycast_analysis.report import write_tables

SAMPLES = paths.SHARED / "motive_samples"


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    d = tmp_path_factory.mktemp("tip")
    with_tip = d / "forward_before_1.csv"
    no_tip = d / "forward_before_2.csv"
    export_motive_csv(sim_like(), with_tip, arm_markers=False, yaw_deg=30.0)
    export_motive_csv(
        sim_like(), no_tip, arm_markers=False, yaw_deg=30.0, stations=["J0", "J1", "J2"]
    )
    return with_tip, no_tip


def test_tipless_take_rejected_by_default(takes, tmp_path, capsys):
    _, no_tip = takes
    out = tmp_path / "o.json"
    assert main(["analyze", str(no_tip), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"{no_tip}: no rod tip marker: no labeled marker is named like *tip*" in err
    assert "found: Rod:J0, Rod:J1, Rod:J2" in err and not out.exists()


def test_farthest_fallback_flags_the_trial_and_the_cast(takes, tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    # J2 bends the chord less (1.7 deg) than the tip does: a lower min_bend lets it pass;
    # it is half the rod from the butt, which the rod-length check refuses (tolerance 0.2):
    # 0.6 lets this implausible take through to test the fallback's flags
    cfg.write_text(
        "tracks:\n  tip_fallback: farthest\n"
        "analysis:\n  min_bend_deg: 1.0\n  rod_length_tolerance: 0.6\n"
    )
    jsons = []
    for take in takes:
        out = tmp_path / f"{take.stem}.json"
        assert main(["analyze", str(take), "--config", str(cfg), "-o", str(out)]) == 0
        jsons.append(out)
    rec_tip, rec_no = (json.loads(p.read_text()) for p in jsons)
    assert rec_tip["tip_marker"] == "Rod:Tip" and rec_no["tip_marker"] == "Rod:J2"
    assert any("Rod:J2 chosen by heuristic" in w for w in rec_no["warnings"])
    assert not any("heuristic" in w for w in rec_tip["warnings"])
    # another marker, another amplitude: the warning is not cosmetic
    assert rec_no["peak_to_peak_m"] != pytest.approx(rec_tip["peak_to_peak_m"], rel=0.05)
    outs = [tmp_path / n for n in ("p.csv", "s.csv", "r.csv", "n.csv")]
    pkg = load_config(None)
    pkg["workflow"] = {**pkg["workflow"], "raw_dir": str(tmp_path / "none"), "casts": ["forward"]}
    write_tables(jsons, cfg=pkg, loop_files=[], peak_to_peak=outs[0], summary=outs[1],
                 rejected=outs[2], plan_out=outs[3])  # fmt: skip
    peak = {r["trial"]: r for r in _rows(outs[0])}
    assert peak["forward_before_2"]["tip_marker"] == "Rod:J2"
    assert "chosen by heuristic" in peak["forward_before_2"]["warnings"]
    assert "heuristic" not in peak["forward_before_1"]["warnings"]
    (summ,) = _rows(outs[1])
    assert "takes disagree on the markers" in summ["warning"]
    assert "tip Rod:J2" in summ["warning"] and "tip Rod:Tip" in summ["warning"]
    assert "tip chosen by heuristic in forward_before_2" in summ["warning"]
    # the report shows both
    html_out, pdf_out = tmp_path / "r.html", tmp_path / "r.pdf"
    rc = main(
        ["pipeline", "report", "--analyses", *map(str, jsons), "--peak-to-peak", str(outs[0]),
         "--summary", str(outs[1]), "--rejected", str(outs[2]), "--plan", str(outs[3]),
         "--html", str(html_out), "--pdf", str(pdf_out)]
    )  # fmt: skip
    assert rc == 0
    page = html.unescape(html_out.read_text())
    assert "Takes rejected, flagged or without a model" in page and "cast forward" in page
    assert "takes disagree on the markers" in page and "Rod:J2 chosen by heuristic" in page


def _rows(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.skipif(not SAMPLES.is_dir(), reason="../shared/motive_samples absent")
@pytest.mark.parametrize(
    "name",
    [
        "apple_gripper_v1.21_50Hz_m_quat_rb_rbmarkers_markers.csv",
        "hmv-s16_v1.21_120Hz_m_quat_rb_rbmarkers_markers.csv",
    ],
)
def test_real_take_without_rod_markers(tmp_path, capsys, name):
    assert main(["analyze", str(SAMPLES / name), "-o", str(tmp_path / "o.json")]) == 1
    err = capsys.readouterr().err
    assert "no rod markers: no labeled marker is named like *tip*" in err
    assert "(found: Rigid Body 1:Marker1, Rigid Body 1:Marker2" in err
    assert "damping ratio" not in err and "never straightens" not in err


def test_sheet_tip_marker_still_wins(takes, tmp_path):
    _, no_tip = takes
    cfg = tmp_path / "c.yaml"
    # J2 is half the rod from the butt: a tolerance of 0.6 lets the rod-length check pass it
    cfg.write_text("analysis:\n  min_bend_deg: 1.0\n  rod_length_tolerance: 0.6\n")
    out = tmp_path / "o.json"
    assert main(["analyze", str(no_tip), "--config", str(cfg), "--tip-marker", "Rod:J2",
                 "-o", str(out)]) == 0  # fmt: skip
    rec = json.loads(out.read_text())
    assert rec["tip_marker"] == "Rod:J2" and not any("heuristic" in w for w in rec["warnings"])
