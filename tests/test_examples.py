"""Every example script runs to completion."""

import pathlib
import runpy

import pytest

EXAMPLES = sorted((pathlib.Path(__file__).parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path, capsys, monkeypatch):
    # As `python examples/NN.py` runs it: without pytest's own arguments, which an example
    # taking an output path would otherwise write over (a test file, once).
    monkeypatch.setattr("sys.argv", [str(path)])
    runpy.run_path(str(path), run_name="__main__")
    assert capsys.readouterr().out.strip()


def test_examples_are_numbered_short_and_use_only_the_public_api():
    assert len(EXAMPLES) >= 5
    for number, path in enumerate(EXAMPLES, start=1):
        assert path.name.startswith(f"{number:02d}_"), path.name
        text = path.read_text()
        assert len(text.splitlines()) < 60, path.name
        imports = [line for line in text.splitlines() if "throwplan" in line
                   and line.startswith(("from ", "import "))]
        assert imports == ["import throwplan as tp"] or imports == [
            line for line in imports if line.startswith("from throwplan import")], path.name
