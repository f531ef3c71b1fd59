"""Every ```python block of every docs page (docs/**/*.md) and of README.md
runs as written.

A block is run in a fresh namespace, in a temporary working directory, with
the sweep-runner registry restored afterwards.  A block that is genuinely slow
or needs LAMMPS carries a marker comment on the line just before its fence,
invisible in the rendered page::

    <!-- docs-test: slow -->
    <!-- docs-test: slow, lammps -->

``slow`` marks the test ``@pytest.mark.slow``; ``lammps`` skips it where the
``lammps`` module is missing.  Every block, marked or not, must at least
compile (a fast test), so a template that raises SyntaxError cannot come back.

The README's output example is checked by
``tests/test_scenes.py::test_readme_example_output_is_real``, with the same
idea (the text between fences, compared with a real run).  Generated pages
(docs/_build, the gallery sphinx-gallery writes) are not sources and are left
out.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import reusing_lammps_runs

ROOT = Path(__file__).resolve().parents[1]
_GENERATED_DIRS = ("_build", "gallery")
DOC_FILES = [ROOT / "README.md"] + sorted(
    p for p in (ROOT / "docs").rglob("*.md")
    if not set(p.relative_to(ROOT / "docs").parts[:-1]) & set(_GENERATED_DIRS))
MARKER = re.compile(r"^<!--\s*docs-test:\s*(.*?)\s*-->\s*$")
KNOWN_MARKS = {"slow", "lammps"}


def fenced_blocks(path: Path, lang: str = "python") -> list[tuple[int, set, str]]:
    """``(line of the opening fence, marks, code)`` of each ```lang block of ``path``."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out = []
    i = 0
    while i < len(lines):
        if lines[i].strip() == f"```{lang}":
            start = i
            j = i + 1
            while j < len(lines) and lines[j].strip() != "```":
                j += 1
            if j == len(lines):
                raise AssertionError(f"{path.name}:{start + 1}: unclosed ```{lang} block")
            m = MARKER.match(lines[start - 1]) if start else None
            marks = {t.strip() for t in m.group(1).split(",")} if m else set()
            out.append((start + 1, marks, "\n".join(lines[start + 1:j]) + "\n"))
            i = j
        i += 1
    return out


def _blocks():
    params = []
    for path in DOC_FILES:
        for line, marks, code in fenced_blocks(path):
            rel = path.relative_to(ROOT).as_posix()
            params.append(pytest.param(rel, line, marks, code, id=f"{rel}:{line}",
                                       marks=[pytest.mark.slow] if "slow" in marks else []))
    return params


BLOCKS = _blocks()


def test_blocks_found_and_markers_known():
    names = {p.values[0] for p in BLOCKS}
    assert {"docs/sweeps.md", "docs/couette.md", "docs/dem.md", "docs/tutorial.md",
            "docs/howto/closure.md"} <= names
    for p in BLOCKS:
        rel, line, marks, _ = p.values
        assert marks <= KNOWN_MARKS, f"{rel}:{line}: unknown docs-test marks {marks - KNOWN_MARKS}"


@pytest.mark.parametrize("rel, line, marks, code", [p.values for p in BLOCKS],
                         ids=[p.id for p in BLOCKS])
def test_block_compiles(rel, line, marks, code):
    compile(code, f"{rel}:{line}", "exec")


@pytest.mark.slow
@pytest.mark.parametrize("rel, line, marks, code", BLOCKS)
def test_block_runs(rel, line, marks, code, tmp_path, monkeypatch):
    if "lammps" in marks:
        pytest.importorskip("lammps", reason="the block runs LAMMPS: the dem extra (part of .[test], which CI installs) is not installed")
    from granmc.sweeps import runners
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    saved = dict(runners._RUNNERS)
    try:
        # line numbers in a traceback are the doc's own: pad to the fence.  Two
        # pages run the same DemShear case: its LAMMPS integration runs once
        with reusing_lammps_runs():
            exec(compile("\n" * line + code, str(ROOT / rel), "exec"), {"__name__": "__docs__"})
    finally:
        runners._RUNNERS.clear()
        runners._RUNNERS.update(saved)


def _output_after(path: Path, line: int) -> str | None:
    """The ```text block right after the python block whose fence is at ``line``
    (blank lines between), or None: what the page says the block prints."""
    lines = path.read_text(encoding="utf-8").splitlines()
    j = line
    while lines[j].strip() != "```":
        j += 1
    j += 1
    while j < len(lines) and not lines[j].strip():
        j += 1
    if j >= len(lines) or lines[j].strip() != "```text":
        return None
    k = j + 1
    while lines[k].strip() != "```":
        k += 1
    return "\n".join(lines[j + 1:k]) + "\n"


_NUMBER = re.compile(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?%?")


@pytest.mark.slow
def test_tutorial_runs_top_to_bottom_in_one_folder_and_prints_what_it_shows(tmp_path, monkeypatch,
                                                                             capsys):
    """docs/tutorial.md, every block in order in one folder, after the README's sweep example
    ran there (their files must not collide): each block prints exactly the ```text block
    the page shows under it (Monte Carlo with a fixed seed: bit for bit on any x86-64 CPU);
    a LAMMPS block, whose last digits depend on the CPU, prints the same lines with the
    numbers masked."""
    import shlex
    from granmc.cli import main
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    sweep = next(ln for ln in readme.splitlines() if ln.startswith("granmc sweep "))
    assert main(shlex.split(sweep)[1:] + ["--quiet"]) == 0
    capsys.readouterr()
    page = ROOT / "docs" / "tutorial.md"
    blocks = fenced_blocks(page)
    shown = 0
    with reusing_lammps_runs():
        for line, marks, code in blocks:
            if "lammps" in marks:
                pytest.importorskip("lammps")
            exec(compile("\n" * line + code, str(page), "exec"), {"__name__": "__docs__"})
            printed = capsys.readouterr().out
            want = _output_after(page, line)
            assert want is not None, f"tutorial.md:{line}: the block's output is not shown"
            shown += 1
            if "lammps" in marks:
                printed, want = _NUMBER.sub("#", printed), _NUMBER.sub("#", want)
            assert printed == want, f"tutorial.md:{line}"
    assert shown == len(blocks) == 3


def shell_examples(path: Path) -> list[tuple[int, str, str]]:
    """``(line, command, shown output)`` of each one-line ``granmc ...`` block that the
    page follows with a short paragraph saying it "prints" and a block of that output."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i + 2 < len(lines):
        if lines[i].strip() == "```" and lines[i + 1].startswith("granmc ") and lines[i + 2].strip() == "```":
            j, para = i + 3, []
            while j < len(lines) and not lines[j].startswith("```"):
                para.append(lines[j])
                j += 1
            if j < len(lines) and lines[j].strip() == "```" and "prints" in " ".join(para) and len(para) <= 3:
                k = j + 1
                while lines[k].strip() != "```":
                    k += 1
                out.append((i + 2, lines[i + 1], "\n".join(lines[j + 1:k]) + "\n"))
                i = k
        i += 1
    return out


SHELL = [pytest.param(p.relative_to(ROOT).as_posix(), line, cmd, want, id=f"{p.relative_to(ROOT).as_posix()}:{line}")
         for p in DOC_FILES for line, cmd, want in shell_examples(p)]


def _tokens(text: str) -> list:
    """Words exactly, numbers as floats (a solver's last digits vary between CPUs)."""
    out = []
    for tok in text.split():
        try:
            out.append(float(tok.rstrip(",)").lstrip("(")))
        except ValueError:
            out.append(tok)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("rel, line, cmd, want", [p.values for p in SHELL], ids=[p.id for p in SHELL])
def test_shown_command_output_is_what_it_prints(rel, line, cmd, want, tmp_path, monkeypatch, capsys):
    """A page's ``granmc ...`` example prints what the page shows under it (stdout, then
    granmc's own lines on stderr): words exactly, every number to 1e-6 relative."""
    import shlex
    from granmc.cli import main
    assert len(SHELL) >= 2
    monkeypatch.chdir(tmp_path)
    rc = main(shlex.split(cmd)[1:])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    got, exp = _tokens(cap.out + cap.err), _tokens(want)
    assert len(got) == len(exp), f"{rel}:{line}\n{cap.out}{cap.err}"
    for g, w in zip(got, exp):
        if isinstance(w, float) and isinstance(g, float):
            assert g == pytest.approx(w, rel=1e-6, abs=1e-12), (rel, line, g, w)
        else:
            assert g == w, (rel, line, g, w)
