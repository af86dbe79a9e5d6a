"""Content digests of the workflow's source files, one small manifest file each.

Snakemake decides a rerun by dates: a job reruns when an input is newer than
its outputs. A take replaced by an older file of other content (``cp -p``,
``rsync -a``, ``tar x`` keep the source's mtime) is then never analysed again,
and a take dated in the future (``touch -d 2030-01-01``, a camera PC with a
wrong clock) is newer than any output for ever: Snakemake reruns its job on
every run and fails it ("Output ... has older modification time than input
... clock skew"). Snakemake 9 keeps input checksums only to *skip* a rerun
(a newer input of the same content), never to make one, and
``ensure(..., sha256=...)`` checks an output after its job; neither sees a
source file's content change.

So the workflow does not give Snakemake a source file (a raw take, the
trials sheet, the lab's commanded cast) as an input, but its *manifest*
(:func:`update_manifest`): a small JSON file under ``results/`` holding the
file's SHA-256, rewritten with a new mtime only when that digest changes.
Its mtime therefore moves with the content, and only with it, at the time of
the run (never in the future): a changed content reruns what reads the
file, a changed date alone reruns nothing.

Hashing every take on every run would cost a read of the whole raw folder, so
the manifest also keeps the file's stat key, ``(st_ino, st_size,
st_mtime_ns, st_ctime_ns)``, and the digest is computed again only when the
key changes. The ctime is what catches ``cp -p``: copying onto an existing
take keeps its inode, and ``-p`` restores size and mtime, but the kernel sets
the ctime on every write and no tool can set it back, short of setting the
system clock back (``rsync -a`` and ``tar x`` create a new inode as well). A
key whose ctime is within :data:`RACY_S` of the moment of hashing is not kept
(the file may still be written in the same clock tick: git's "racy" entries),
so the next run hashes that file again. When only the key changes (a
``touch``, a ``chmod``, a new hard link), the manifest is rewritten with the
new key and its old mtime put back, so that nothing reruns.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from ._atomic import atomic_path

#: A stat key whose ctime is this close to the hashing time is not cached [s].
RACY_S = 2.0
#: Entries of a stat key (inode, size, mtime, ctime).
_KEY_LEN = 4
#: Hashing reads this much at a time [bytes].
_CHUNK = 1 << 20
#: Largest manifest read [bytes] (a manifest is ~300 bytes; anything bigger is not one).
_MAX_MANIFEST_BYTES = 1 << 16


@dataclass(frozen=True)
class SourceDigest:
    """A source file's content digest, as its manifest keeps it.

    Attributes
    ----------
    file : str
        The file, as the workflow names it (project-relative).
    sha256 : str
        SHA-256 of its content [hex].
    stat_key : tuple of int or None
        ``(st_ino, st_size, st_mtime_ns, st_ctime_ns)`` of the file when it
        was hashed; None: not to be trusted (hash again next time). No
        ``st_dev``: a network file system's differs from host to host (the
        cluster's jobs plan the run too), and the inode is the server's.
    """

    file: str
    sha256: str
    stat_key: tuple[int, ...] | None

    def to_json(self) -> str:
        return (
            json.dumps(
                {
                    "file": self.file,
                    "sha256": self.sha256,
                    "stat_key": list(self.stat_key) if self.stat_key is not None else None,
                },
                indent=2,
            )
            + "\n"
        )


def _stat_key(st: os.stat_result) -> tuple[int, ...]:
    return (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def file_sha256(path: str | Path) -> str:
    """SHA-256 [hex] of a file's content, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(manifest: str | Path) -> SourceDigest | None:
    """The digest a manifest holds, or None (missing, or not a manifest this module wrote)."""
    try:
        with open(manifest, "rb") as fh:
            raw = fh.read(_MAX_MANIFEST_BYTES + 1)
        doc = json.loads(raw.decode("utf-8")) if len(raw) <= _MAX_MANIFEST_BYTES else None
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(doc, dict):
        return None
    file, sha, key = doc.get("file"), doc.get("sha256"), doc.get("stat_key")
    if not (isinstance(file, str) and isinstance(sha, str) and len(sha) == 64):
        return None
    if not (
        key is None
        or (isinstance(key, list) and len(key) == _KEY_LEN and all(type(k) is int for k in key))
    ):
        return None
    return SourceDigest(file, sha, tuple(key) if key is not None else None)


def digest_source(file: str | Path, cached: SourceDigest | None = None) -> SourceDigest:
    """The digest of ``file``: ``cached``'s if its stat key still matches, else computed.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    name = str(file)
    st = os.stat(file)
    key = _stat_key(st)
    if cached is not None and cached.file == name and cached.stat_key == key:
        return cached
    for _ in range(3):
        started_ns = time.time_ns()
        sha = file_sha256(file)
        after = _stat_key(os.stat(file))
        if after == key:
            break
        key = after  # written while it was read: read it again
    else:
        return SourceDigest(name, sha, None)  # still being written: hash it again next run
    racy = key[3] > started_ns - int(RACY_S * 1e9)
    return SourceDigest(name, sha, None if racy else key)


def update_manifest(file: str | Path, manifest: str | Path) -> tuple[SourceDigest, bool]:
    """Bring ``manifest`` up to date with ``file``'s content; return (digest, content changed).

    The manifest is written atomically. A new digest (or a missing or unreadable
    manifest) writes it with a new mtime: what reads the file reruns. The same
    digest under a new stat key (or file name) rewrites it with its old mtime,
    so that nothing reruns; an unchanged one is left alone.

    Raises
    ------
    OSError
        The file cannot be read, or the manifest cannot be written.
    """
    m = Path(manifest)
    cached = read_manifest(m)
    digest = digest_source(file, cached)
    if cached is not None and digest == cached:
        return digest, False
    changed = cached is None or cached.sha256 != digest.sha256
    old = None if changed else os.stat(m)
    # renamed into place but not fsynced (a few ms each, for hundreds of takes): a
    # manifest a crash leaves empty reads as missing, which reruns its take, the safe side
    with atomic_path(m) as tmp:
        tmp.write_text(digest.to_json(), encoding="utf-8")
    if old is not None:
        with contextlib.suppress(OSError):
            os.utime(m, ns=(old.st_atime_ns, old.st_mtime_ns))
    return digest, changed
