"""Every registered output writer passes the same contract (a new writer gets this test by registering)."""
from __future__ import annotations

import pytest

from cdpm_plan.registry import WRITERS

from helpers.plans import synthetic_plan


@pytest.mark.parametrize("name", WRITERS.names())
def test_writer_writes_only_the_files_it_names(tmp_path, name):
    writer = WRITERS.get(name)
    assert isinstance(writer.name, str) and writer.name == name and isinstance(writer.always, bool)
    assert writer.description and "\n" not in writer.description
    seen: list[float] = []
    files = writer.write(synthetic_plan(30), tmp_path, seen.append)
    assert files, f"{name} wrote nothing"
    assert sorted(p.resolve() for p in files) == sorted(p.resolve() for p in tmp_path.iterdir())
    for p in files:
        assert p.stat().st_size > 0, p.name
        if p.suffix in (".csv", ".json"):
            text = p.read_text(encoding="utf-8")
            assert "nan" not in text.lower().replace("nanos", ""), p.name
    assert all(0.0 <= f <= 1.0 for f in seen) and seen == sorted(seen)


def test_table_formats_are_the_writers_not_always_written():
    from cdpm_plan.io.writers import table_formats

    assert set(table_formats()) == {n for n, w in WRITERS.items() if not w.always}
