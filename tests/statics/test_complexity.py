"""No block of cdpm_plan/statics/ above cyclomatic complexity 15 (radon's grade C at most), so that the heart of
the planner stays readable."""
from pathlib import Path

import pytest

radon_complexity = pytest.importorskip("radon.complexity")

STATICS = Path(__file__).resolve().parents[2] / "cdpm_plan" / "statics"
LIMIT = 15


def _blocks(blocks):
    for b in blocks:
        yield b
        yield from _blocks(getattr(b, "methods", []))
        yield from _blocks(getattr(b, "closures", []))


def test_no_statics_block_above_complexity_15():
    files = sorted(STATICS.glob("*.py"))
    assert len(files) >= 8
    too_complex = [f"{f.name}:{b.lineno} {b.name} ({b.complexity})"
                   for f in files for b in _blocks(radon_complexity.cc_visit(f.read_text()))
                   if b.complexity > LIMIT]
    assert not too_complex, "above cyclomatic complexity 15: " + ", ".join(too_complex)
