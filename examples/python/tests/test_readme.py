"""The README's Python section is a tested example: its pip line names this package, and
every Python block of the section runs as printed."""

from __future__ import annotations

import re

import pytest


def _section(repo):
    text = (repo / "README.md").read_text()
    start = text.index("\n## Python\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else len(text)]


def test_the_readme_states_one_pip_install_line_for_this_package(repo):
    lines = [l for l in (repo / "README.md").read_text().splitlines() if l.strip().startswith("pip install")]
    assert lines, "no line starts with pip install"
    assert all("./examples/python" in l for l in lines)
    assert "pip install ./examples/python" in (repo / "README.md").read_text()


def _blocks(repo):
    return re.findall(r"```python\n(.*?)```", _section(repo), flags=re.S)


def test_the_section_has_python_examples(repo):
    assert len(_blocks(repo)) >= 3


@pytest.mark.parametrize("k", range(3))
def test_each_python_example_of_the_readme_runs_as_printed(repo, k, monkeypatch, capsys):
    blocks = _blocks(repo)
    monkeypatch.chdir(repo)
    exec(compile(blocks[k], f"README.md Python block {k + 1}", "exec"), {"__name__": "__readme__"})
    if "caught:" in blocks[k]:
        assert "caught:" in capsys.readouterr().out, "the broken allocator was not caught"
