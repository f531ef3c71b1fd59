"""The documentation site: it builds with warnings as errors, every
public name has an API entry, the generated reference pages are current, the
gallery scripts run and draw, and the README stays short and runnable."""
from __future__ import annotations

import os
import re
import runpy
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

GENERATORS = ["gen_cli_doc", "gen_warnings_doc", "gen_api_doc"]


@pytest.mark.parametrize("name", GENERATORS)
def test_generated_reference_page_is_current(name, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    mod = __import__(name)
    with open(mod.OUT, encoding="utf-8") as f:
        assert f.read() == mod.render(), f"{os.path.relpath(mod.OUT, ROOT)} is stale: run scripts/{name}.py"


@pytest.mark.slow
def test_generated_results_keys_page_is_current():
    import gen_results_doc
    with open(gen_results_doc.OUT, encoding="utf-8") as f:
        assert f.read() == gen_results_doc.render(), \
            "docs/reference/results.md is stale: run scripts/gen_results_doc.py"


def test_every_public_name_has_an_api_entry():
    import granmc
    text = (ROOT / "docs" / "reference" / "api.rst").read_text(encoding="utf-8")
    entries = set(re.findall(r"^\.\. auto\w+:: granmc\.(\w+)$", text, re.M))
    missing = set(granmc.__all__) - entries
    assert not missing, f"public names without an API entry: {sorted(missing)}"
    assert entries <= set(granmc.__all__), "an API entry names something not in granmc.__all__"


def test_every_page_is_in_the_toctree_or_generated():
    # sphinx -W fails on an orphan page too; this says which one, without a build
    index = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"^([\w/]+)$", index, re.M))
    pages = {p.relative_to(ROOT / "docs").with_suffix("").as_posix()
             for p in (ROOT / "docs").rglob("*") if p.suffix in (".md", ".rst")
             and not {"_build", "gallery"} & set(p.relative_to(ROOT / "docs").parts)}
    pages -= {"index", "sg_execution_times"}
    assert pages <= listed, f"pages in no toctree: {sorted(pages - listed)}"


def test_warning_codes_table_lists_the_validity_codes():
    import gen_warnings_doc
    codes = gen_warnings_doc.codes()
    assert {"dense", "dilute", "strong-gradient", "negative-weight", "not-converged",
            "ignored-input"} <= set(codes)
    assert "granmc.theory.validity" in codes["dilute"]["modules"]


def test_exit_statuses_come_from_the_cli_docstring():
    import gen_cli_doc
    rows, _ = gen_cli_doc.exit_statuses()
    from granmc.cli import common
    codes = {getattr(common, k) for k in dir(common) if k.startswith("EXIT_")}
    assert {int(s) for s, _ in rows} == codes and len(codes) == 8


GALLERY = sorted((ROOT / "examples").glob("plot_*.py"))


def test_gallery_has_examples():
    assert len(GALLERY) >= 3
    for path in GALLERY:
        head = path.read_text(encoding="utf-8").lstrip()
        assert head.startswith('"""'), f"{path.name}: sphinx-gallery needs a docstring title"


@pytest.mark.slow
@pytest.mark.parametrize("path", GALLERY, ids=[p.name for p in GALLERY])
def test_gallery_script_runs_and_draws(path, tmp_path, monkeypatch):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    monkeypatch.chdir(tmp_path)
    plt.close("all")
    try:
        runpy.run_path(str(path), run_name="__main__")
        assert plt.get_fignums(), f"{path.name} drew no figure"
    finally:
        plt.close("all")


@pytest.mark.slow
def test_site_builds_with_warnings_as_errors(tmp_path):
    pytest.importorskip("sphinx", reason="the docs extra (part of .[test]) is not installed")
    for mod in ("myst_parser", "numpydoc", "sphinx_gallery", "furo"):
        pytest.importorskip(mod, reason="the docs extra (part of .[test]) is not installed")
    # the gallery scripts run in their own tests above; here they are not re-run
    env = dict(os.environ, GRANMC_DOCS_NO_GALLERY="1", MPLBACKEND="Agg")
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"), str(out)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert (out / "reference" / "api.html").exists() and (out / "gallery" / "index.html").exists()
    api = (out / "reference" / "api.html").read_text(encoding="utf-8")
    import granmc
    for name in granmc.__all__:
        if name != "__version__":
            assert f'id="granmc.{name}"' in api, f"granmc.{name} not rendered on the API page"


# ---------------------------------------------------------------- README

README = (ROOT / "README.md").read_text(encoding="utf-8")


def _readme_code_lines():
    lines, fence = [], False
    for line in README.splitlines():
        if line.startswith("```"):
            fence = not fence
            continue
        if fence:
            lines.append(line)
    return lines


def test_readme_is_short_and_keeps_the_two_commands():
    assert len(README.splitlines()) <= 160
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()[-1]
    code = _readme_code_lines()
    assert ci in code, "the README's test command must be exactly the one .ci/run runs"
    assert any(ln.startswith('python3 -m venv .venv && .venv/bin/pip install -q ".[plot]" && '
                             ".venv/bin/granmc estimate ") for ln in code)
    assert "python -m sphinx -W" in README and "docs/tutorial.md" in README


def test_readme_granmc_lines_parse():
    # every `granmc ...` line of a README code block is a valid command line
    # (the hook runs them; this catches a renamed flag without running them)
    from granmc.cli import build_parser
    parser = build_parser()
    cmds = [ln for ln in _readme_code_lines() if ln.startswith("granmc ")]
    cmds += [ln.split(".venv/bin/granmc ", 1)[1] for ln in _readme_code_lines() if ".venv/bin/granmc " in ln]
    assert len(cmds) >= 4
    for ln in cmds:
        argv = shlex.split(ln.removeprefix("granmc "))
        parser.parse_args(argv)


def test_readme_main_job_is_inside_the_theory(capsys):
    # the default case users run first must not carry a validity warning
    from granmc.cli import main
    line = next(ln for ln in _readme_code_lines() if ".venv/bin/granmc estimate " in ln)
    argv = shlex.split(line.split(".venv/bin/granmc ", 1)[1]) + ["--samples", "4096", "--strict"]
    assert main(argv) == 0, capsys.readouterr().err


def test_every_page_has_one_title():
    """A page with two top-level headings shows each in the site's navigation as if it
    were a page (performance.md's pasted benchmark headers did, and the commands page's
    one section per command): one '# ' heading per page, outside code blocks."""
    docs = Path(__file__).resolve().parents[1] / "docs"
    bad = {}
    for p in sorted(docs.rglob("*.md")):
        if {"_build", "gallery"} & set(p.relative_to(docs).parts):
            continue
        inside, titles = False, 0
        for line in p.read_text(encoding="utf-8").splitlines():
            if line.startswith("```"):
                inside = not inside
            elif not inside and line.startswith("# "):
                titles += 1
        if titles != 1:
            bad[p.relative_to(docs).as_posix()] = titles
    assert bad == {}
