"""Publishing the built report: the last complete report stays until a new complete one.

:func:`publish_report` copies ``results/report/`` into ``reports/`` part by part,
each replaced whole (a rename), the figures folder swapped in one step; a
report that is not complete publishes nothing; a killed publish leaves only
temporaries, which the next run's start removes.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from flycast_analysis.cli import main
from flycast_analysis.run import _publish as publish_module
from flycast_analysis.run import publish_report, remove_stale_temporaries


def _build(root: Path, tag: str, figures: tuple[str, ...] = ("01-cast.png", "02-model.png")):
    (root / "figures").mkdir(parents=True, exist_ok=True)
    (root / "summary.html").write_text(f"<html>{tag}</html>")
    (root / "summary.pdf").write_bytes(f"%PDF {tag}".encode())
    for f in figures:
        (root / "figures" / f).write_bytes(f"png {tag} {f}".encode())
    return root / "summary.html", root / "summary.pdf", root / "figures"


def _published(dest: Path) -> dict[str, bytes]:
    return {
        p.relative_to(dest).as_posix(): p.read_bytes()
        for p in sorted(dest.rglob("*"))
        if p.is_file()
    }


class TestPublishReport:
    def test_first_publish(self, tmp_path):
        html, pdf, figs = _build(tmp_path / "build", "one")
        done = publish_report(html, pdf, figs, dest=tmp_path / "reports")
        assert [p.name for p in done] == ["figures", "summary.pdf", "summary.html"]  # HTML last
        assert _published(tmp_path / "reports") == {
            "figures/01-cast.png": b"png one 01-cast.png",
            "figures/02-model.png": b"png one 02-model.png",
            "summary.html": b"<html>one</html>",
            "summary.pdf": b"%PDF one",
        }

    @pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
    def test_a_new_report_replaces_the_old_whole(self, tmp_path, monkeypatch, exchange):
        dest = tmp_path / "reports"
        publish_report(*_build(tmp_path / "b1", "one", ("01-cast.png", "03-old.png")), dest=dest)
        if not exchange:
            monkeypatch.setattr(publish_module, "_exchange", lambda a, b: False)
        publish_report(*_build(tmp_path / "b2", "two"), dest=dest)
        assert _published(dest) == {
            "figures/01-cast.png": b"png two 01-cast.png",
            "figures/02-model.png": b"png two 02-model.png",
            "summary.html": b"<html>two</html>",
            "summary.pdf": b"%PDF two",
        }  # the old figure that the new report has not is gone
        # no temporary left
        assert sorted(p.name for p in dest.iterdir()) == ["figures", "summary.html", "summary.pdf"]

    @pytest.mark.parametrize("missing", ["summary.pdf", "summary.html", "figures"])
    def test_an_incomplete_report_publishes_nothing(self, tmp_path, missing):
        dest = tmp_path / "reports"
        publish_report(*_build(tmp_path / "b1", "one"), dest=dest)
        before = _published(dest)
        html, pdf, figs = _build(tmp_path / "b2", "two")
        victim = tmp_path / "b2" / missing
        if victim.is_dir():
            for p in victim.iterdir():
                p.unlink()
            victim.rmdir()
        else:
            victim.unlink()
        with pytest.raises(FileNotFoundError, match="incomplete"):
            publish_report(html, pdf, figs, dest=dest)
        assert _published(dest) == before

    def test_a_failed_copy_leaves_the_old_parts(self, tmp_path, monkeypatch):
        dest = tmp_path / "reports"
        publish_report(*_build(tmp_path / "b1", "one"), dest=dest)
        before = _published(dest)

        def full_disk(*a, **k):
            raise OSError(28, "No space left on device")

        monkeypatch.setattr(publish_module.shutil, "copytree", full_disk)
        with pytest.raises(OSError, match="No space"):
            publish_report(*_build(tmp_path / "b2", "two"), dest=dest)
        assert _published(dest) == before
        assert sorted(p.name for p in dest.iterdir()) == ["figures", "summary.html", "summary.pdf"]

    def test_cli(self, tmp_path, capsys):
        html, pdf, figs = _build(tmp_path / "b", "one")
        dest = tmp_path / "reports"
        rc = main(["pipeline", "publish-report", "--html", str(html), "--pdf", str(pdf),
                   "--figures-dir", str(figs), "--to", str(dest)])  # fmt: skip
        assert rc == 0 and "published" in capsys.readouterr().out
        assert (dest / "summary.html").read_text() == "<html>one</html>"
        rc = main(["pipeline", "publish-report", "--html", str(tmp_path / "nope.html"),
                   "--pdf", str(pdf), "--to", str(dest)])  # fmt: skip
        err = capsys.readouterr().err
        assert rc == 1 and "nope.html" in err and len(err.strip().splitlines()) == 1


class TestStaleTemporaries:
    def test_files_and_folders_a_killed_publish_left(self, tmp_path, monkeypatch):
        monkeypatch.chdir(tmp_path)
        publish_report(*_build(tmp_path / "results" / "report", "one"), dest="reports")
        (tmp_path / "reports" / ".summary.html.abc123.tmp").write_text("half")
        half = tmp_path / "reports" / ".figures.xyz.tmp"
        half.mkdir()
        (half / "01-cast.png").write_bytes(b"half")
        (half / ".inner.tmp").write_bytes(b"x")
        assert remove_stale_temporaries() == 2
        assert sorted(os.listdir("reports")) == ["figures", "summary.html", "summary.pdf"]
        assert (tmp_path / "reports" / "summary.html").read_text() == "<html>one</html>"
