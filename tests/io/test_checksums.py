"""Source files' manifests: their SHA-256, cached by stat key, changed only with the content.

The cases are the ways a lab replaces or touches a take: ``cp -p`` of other
content onto it (same inode, size and mtime: only the ctime tells), ``rsync
-a`` / ``tar x`` (a new inode, the old mtime), ``touch`` and a future date (a
new mtime, the same content), a file still being written.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import time

import pytest

from flycast_analysis.io import (
    SourceDigest,
    digest_source,
    file_sha256,
    read_manifest,
    update_manifest,
)
from flycast_analysis.io import _checksums as checksums_module


@pytest.fixture(autouse=True)
def no_racy_window(monkeypatch):
    """Cache every key at once (the racy window has its own test)."""
    monkeypatch.setattr(checksums_module, "RACY_S", 0.0)


@pytest.fixture
def take(tmp_path):
    p = tmp_path / "raw" / "t1.csv"
    p.parent.mkdir()
    p.write_bytes(b"frame,x\n0,1.000\n")
    os.utime(p, ns=(1_600_000_000_000_000_000, 1_600_000_000_000_000_000))
    return p


@pytest.fixture
def count_hashes(monkeypatch):
    calls: list[str] = []
    real = checksums_module.file_sha256

    def counting(path):
        calls.append(str(path))
        return real(path)

    monkeypatch.setattr(checksums_module, "file_sha256", counting)
    return calls


class TestFileSha256:
    def test_known_answer(self, tmp_path):
        p = tmp_path / "x"
        p.write_bytes(b"abc")
        assert file_sha256(p) == (
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        )

    def test_empty(self, tmp_path):
        p = tmp_path / "x"
        p.write_bytes(b"")
        assert file_sha256(p) == hashlib.sha256(b"").hexdigest()

    def test_larger_than_a_chunk(self, tmp_path):
        data = os.urandom((1 << 20) * 2 + 17)
        p = tmp_path / "x"
        p.write_bytes(data)
        assert file_sha256(p) == hashlib.sha256(data).hexdigest()


class TestUpdateManifest:
    def test_first_write_then_left_alone(self, take, tmp_path, count_hashes):
        m = tmp_path / "m" / "t1.json"
        digest, changed = update_manifest(take, m)
        assert changed and digest.sha256 == hashlib.sha256(take.read_bytes()).hexdigest()
        doc = json.loads(m.read_text())
        assert doc["file"] == str(take) and doc["sha256"] == digest.sha256
        before = m.stat().st_mtime_ns, m.read_bytes()
        n = len(count_hashes)
        for _ in range(3):
            assert update_manifest(take, m)[1] is False
        assert len(count_hashes) == n  # cached: no read of the take
        assert (m.stat().st_mtime_ns, m.read_bytes()) == before

    def test_cp_p_of_other_content_same_size_and_mtime(self, take, tmp_path):
        """``cp -p`` onto a take: same inode, size and mtime; the ctime moves."""
        m = tmp_path / "t1.json"
        first, _ = update_manifest(take, m)
        assert first.stat_key is not None
        m_mtime = m.stat().st_mtime_ns
        st = os.stat(take)
        other = tmp_path / "other.csv"
        other.write_bytes(b"frame,x\n0,2.000\n")  # same size
        os.utime(other, ns=(st.st_atime_ns, st.st_mtime_ns))
        time.sleep(0.02)  # a later clock tick for the ctime
        subprocess_cp_p(other, take)
        st2 = os.stat(take)
        assert (st2.st_ino, st2.st_size, st2.st_mtime_ns) == (st.st_ino, st.st_size, st.st_mtime_ns)
        digest, changed = update_manifest(take, m)
        assert changed and digest.sha256 == hashlib.sha256(b"frame,x\n0,2.000\n").hexdigest()
        assert m.stat().st_mtime_ns > m_mtime  # newer: what reads the take reruns

    def test_rsync_like_replacement_new_inode_old_mtime(self, take, tmp_path):
        m = tmp_path / "t1.json"
        update_manifest(take, m)
        st = os.stat(take)
        tmp = take.with_name(".t1.csv.partial")
        tmp.write_bytes(b"frame,x\n0,3.000\n")
        os.utime(tmp, ns=(st.st_atime_ns, st.st_mtime_ns - 10**9))  # even older
        os.replace(tmp, take)
        digest, changed = update_manifest(take, m)
        assert changed and read_manifest(m).sha256 == digest.sha256

    @pytest.mark.parametrize("when", ["now", "2030-01-01"], ids=["touch", "future-date"])
    def test_new_date_same_content_reruns_nothing(self, take, tmp_path, when):
        m = tmp_path / "t1.json"
        update_manifest(take, m)
        m_stat = m.stat()
        ns = time.time_ns() if when == "now" else 1_893_456_000_000_000_000
        os.utime(take, ns=(ns, ns))
        digest, changed = update_manifest(take, m)
        assert not changed
        # the cache now holds the new key, under the manifest's old mtime
        assert read_manifest(m).stat_key == digest.stat_key is not None
        assert digest.stat_key[2] == ns  # (inode, size, mtime, ctime)
        assert m.stat().st_mtime_ns == m_stat.st_mtime_ns

    def test_recent_change_is_not_cached(self, take, tmp_path, monkeypatch):
        """A key whose ctime is within RACY_S of the hashing may hide a later write."""
        monkeypatch.setattr(checksums_module, "RACY_S", 2.0)
        take.write_bytes(b"frame,x\n0,4.000\n")
        m = tmp_path / "t1.json"
        digest, _ = update_manifest(take, m)
        assert digest.stat_key is None and read_manifest(m).stat_key is None
        # an old enough change is cached
        monkeypatch.setattr(checksums_module, "RACY_S", 0.0)
        assert digest_source(take).stat_key is not None

    def test_moved_file_is_hashed_again(self, take, tmp_path, count_hashes):
        m = tmp_path / "t1.json"
        update_manifest(take, m)
        moved = take.with_name("t1.c3d")
        shutil.copy2(take, moved)
        n = len(count_hashes)
        digest, changed = update_manifest(moved, m)
        assert len(count_hashes) == n + 1 and not changed and digest.file == str(moved)

    @pytest.mark.parametrize(
        "text",
        ["", "not json", "[1, 2]", '{"file": "x", "sha256": "ab", "stat_key": null}',
         '{"file": "x", "sha256": "' + "a" * 64 + '", "stat_key": [1, 2]}'],
        ids=["empty", "text", "list", "short-sha", "short-key"],
    )  # fmt: skip
    def test_a_broken_manifest_is_rewritten(self, take, tmp_path, text):
        m = tmp_path / "t1.json"
        m.write_text(text)
        digest, changed = update_manifest(take, m)
        assert changed and read_manifest(m) == digest

    def test_missing_file(self, tmp_path):
        with pytest.raises(FileNotFoundError):
            update_manifest(tmp_path / "gone.csv", tmp_path / "m.json")
        assert not (tmp_path / "m.json").exists()

    def test_a_huge_manifest_is_not_read(self, take, tmp_path):
        m = tmp_path / "t1.json"
        m.write_bytes(b" " * (1 << 17))
        assert read_manifest(m) is None


class TestSourceDigest:
    def test_round_trip(self, tmp_path):
        d = SourceDigest("data/raw/t1.csv", "a" * 64, (2, 3, 4, 5))
        p = tmp_path / "m.json"
        p.write_text(d.to_json())
        assert read_manifest(p) == d


def subprocess_cp_p(src, dst) -> None:
    """``cp -p src dst`` (the coreutils one: it opens dst, truncates and writes it)."""
    subprocess.run(["cp", "-p", str(src), str(dst)], check=True)


class TestCost:
    def test_cached_pass_reads_no_take(self, tmp_path, count_hashes):
        """Many takes: the second pass stats each and reads its small manifest only."""
        raw = tmp_path / "raw"
        raw.mkdir()
        files = []
        for i in range(200):
            p = raw / f"t{i}.csv"
            p.write_bytes(os.urandom(2048))
            files.append(p)
        for p in files:
            update_manifest(p, tmp_path / "m" / f"{p.stem}.json")
        n = len(count_hashes)
        for p in files:
            assert update_manifest(p, tmp_path / "m" / f"{p.stem}.json")[1] is False
        assert len(count_hashes) == n
