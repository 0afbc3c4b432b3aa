"""The documentation: it builds with every warning an error (a broken reference, a docstring
that is not valid reStructuredText, an example that fails), the machine-file reference lists
every key a machine file can set, and what the README shows runs."""

import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
DOCS = ROOT / "docs"


@pytest.mark.slow
def test_the_docs_build_with_warnings_as_errors(tmp_path):
    """Built from a copy (the gallery and the API pages are generated into the source tree)."""
    shutil.copytree(DOCS, tmp_path / "docs", ignore=shutil.ignore_patterns("_build", "api", "gallery"))
    (tmp_path / "samples").symlink_to(ROOT / "samples")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                          str(tmp_path / "docs"), str(tmp_path / "out")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-4000:]
    html = (tmp_path / "out" / "commands.html").read_text()
    for command in ("plan", "check", "setup", "batch", "inspect", "workspace"):
        assert f'id="pmcam-{command}"' in html
    assert (tmp_path / "out" / "api" / "pmcam.machine.kinematics.html").exists()
    assert (tmp_path / "out" / "gallery" / "plot_resolve_helix.html").exists()


def _keys(tree: dict, prefix: str = "") -> set:
    out = set()
    for key, value in tree.items():
        out |= _keys(value, f"{prefix}{key}.") if isinstance(value, dict) else {f"{prefix}{key}"}
    return out


def test_the_machine_file_reference_lists_every_key_of_seed():
    text = (DOCS / "machine-file.md").read_text()
    seed = tomllib.loads((ROOT / "pmcam" / "machine" / "bundled" / "seed.toml").read_text())
    sections = {m.group(1) for m in re.finditer(r"^## `\[(\w+)\]`", text, re.M)}
    assert sections == {k for k, v in seed.items() if isinstance(v, dict)}
    for key in _keys(seed):
        section, _, leaf = key.rpartition(".")
        body = text.split(f"## `[{section}]`")[1].split("\n## ")[0] if section else text
        assert f"| `{leaf}` |" in body, key
    assert "| `inherits` |" in text


def test_the_readmes_machine_file_loads_and_inherits(tmp_path):
    from pmcam.machine import load_machine
    readme = (ROOT / "README.md").read_text()
    toml = readme.split("```toml\n")[1].split("```")[0]
    (tmp_path / "m.toml").write_text(toml)
    m = load_machine(tmp_path / "m.toml")
    assert (m.name, m.length_unit) == ("my-machine", "dm")
    assert list(m.actuators.velocity_max) == [0.8] * 5 + [0.6] * 2


def test_the_readme_is_a_guide_of_at_most_150_lines():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 150


def test_no_shared_path_nor_issue_number_in_what_users_read():
    texts = [ROOT / "README.md", *DOCS.glob("*.md"), *(ROOT / "pmcam").rglob("*.py"), *(ROOT / "cli").rglob("*.py")]
    for path in texts:
        text = path.read_text()
        assert "../shared" not in text and "spec/" not in text, path
        assert not re.search(r"(?i)\bissue \d+", text), path
