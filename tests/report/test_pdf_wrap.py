"""The PDF's word wrap against the plain greedy wrap that adds one word at a time.

The report's wrap guesses each line's break from the characters' mean width
and measures only near it; the lines must be exactly those of measuring after
every word (the oracle below), on text with empty words (double spaces),
words longer than a line, line breaks, bold and every font size of the PDF.
"""

from __future__ import annotations

import random

import pytest

from flycast_analysis.report import _pdf


def greedy_wrap(text: str, width_in: float, size: float, bold: bool) -> list[str]:
    """Word wrap measuring the line after every word (the oracle)."""
    lines: list[str] = []
    for para in text.split("\n"):
        line = ""
        for word in para.split(" "):
            cand = f"{line} {word}" if line else word
            if _pdf._width_in(cand, size, bold) <= width_in:
                line = cand
                continue
            if line:
                lines.append(line)
            while _pdf._width_in(word, size, bold) > width_in and len(word) > 1:
                k = len(word)
                while k > 1 and _pdf._width_in(word[:k], size, bold) > width_in:
                    k -= 1
                lines.append(word[:k])
                word = word[k:]
            line = word
        lines.append(line)
    return lines


def random_text(rng: random.Random) -> str:
    alphabet = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789.,;:()%=-_/ωζ"
    words = []
    for _ in range(rng.randint(0, 60)):
        r = rng.random()
        if r < 0.06:
            words.append("")  # two spaces in a row
        elif r < 0.09:
            words.append("".join(rng.choice(alphabet) for _ in range(rng.randint(30, 60))))
        elif r < 0.12:
            words.append("\n" + rng.choice(alphabet))
        else:
            words.append("".join(rng.choice(alphabet) for _ in range(rng.randint(1, 12))))
    return (" " if rng.random() < 0.1 else "") + " ".join(words)


@pytest.mark.parametrize("seed", range(6))
def test_same_lines_as_one_word_at_a_time(seed):
    rng = random.Random(seed)
    for _ in range(8):
        text = random_text(rng)
        width = rng.choice([0.3, 1.0, 2.5, _pdf.TEXT_W])
        size = rng.choice([_pdf.TABLE_PT, _pdf.BODY_PT, 10.0, 11.0])
        bold = rng.random() < 0.3
        assert _pdf._wrap(text, width, size, bold) == greedy_wrap(text, width, size, bold), (
            text,
            width,
            size,
            bold,
        )


def test_every_line_fits_and_nothing_is_lost():
    text = "the rod tip rings after the rod straight position " * 12 + "x" * 400
    lines = _pdf._wrap(text, 2.0, _pdf.BODY_PT)
    assert all(_pdf._width_in(line, _pdf.BODY_PT) <= 2.0 for line in lines)
    assert "".join(lines).replace(" ", "") == text.replace(" ", "")
    assert len(lines) > 10
