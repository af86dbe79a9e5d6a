"""Where the tests find things: the repository, the test data, the shared reference folder."""

from __future__ import annotations

from pathlib import Path

#: The tests folder.
TESTS = Path(__file__).resolve().parent
#: The repository root.
REPO = TESTS.parent
#: The project's own small fixtures.
DATA = TESTS / "data"
#: The reference folder beside the repository (``../shared``); tests that read it skip
#: cleanly when it is absent.
SHARED = REPO.parent / "shared"
