"""The documentation site builds with warnings as errors (a broken reference, a malformed
docstring or a missing page fails here), and the README stays a front page."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(shutil.which("sphinx-build") is None and
                    not (Path(sys.executable).parent / "sphinx-build").exists(),
                    reason="the docs tools are not installed (pip install -e '.[docs]')")
def test_docs_build_with_warnings_as_errors(tmp_path):
    sphinx = Path(sys.executable).parent / "sphinx-build"
    result = subprocess.run([str(sphinx) if sphinx.exists() else "sphinx-build", "-W",
                             "--keep-going", "-q", "-b", "html", str(ROOT / "docs"),
                             str(tmp_path / "html")], capture_output=True, text=True,
                            cwd=ROOT, timeout=900)
    assert result.returncode == 0, result.stderr[-4000:]
    html = tmp_path / "html"
    for page in ("index", "api", "learning", "robot", "cable_spine", "speed"):
        assert (html / f"{page}.html").is_file(), page
    # The API reference is generated from the docstrings: a LeafSystem and its ports show.
    api = (html / "api.html").read_text()
    assert "PolicySystem" in api and "CableForces" in api and "measured_joint_state" in api
    # Every page names the project, its version and licence (the footer once read
    # "Copyright ©" with nothing after it).
    from importlib.metadata import version
    for page in html.glob("*.html"):
        text = page.read_text()
        assert f"tqbot-drake {version('tqbot-drake')}" in text, page.name
        assert "BSD-3-Clause" in text and "tqbot-drake developers" in text, page.name


def test_readme_is_a_front_page_linking_every_docs_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    for page in (ROOT / "docs").glob("*.md"):
        if page.stem not in ("index", "api"):
            assert f"docs/{page.name}" in readme, page.name


def test_the_instruction_count_script_refuses_to_run_outside_callgrind(tmp_path):
    # docs/bench/callgrind_floor.py (docs/speed.md's instruction counts) counts nothing
    # without valgrind: it says how to run it instead of printing figures of no meaning.
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    result = subprocess.run([sys.executable, str(ROOT / "docs" / "bench" / "callgrind_floor.py"),
                             "--out", str(tmp_path)], capture_output=True, text=True,
                            env=env, timeout=120)
    assert result.returncode == 2
    assert "valgrind --tool=callgrind --instr-atstart=no" in result.stderr
    assert not list(tmp_path.iterdir())
