"""The repository explains itself: no tracked file, and no report formation-mj writes, cites the
development notes or the papers' text files that live outside the repository (docs/papers.md and
docs/models.md and docs/mjcf-modeling.md carry what the code relies on)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from formation_mj.audit import PLANTS, Verdict, load_claims, report
from formation_mj.cli import main
from formation_mj.resources import claims_file

ROOT = Path(__file__).resolve().parents[1]
OUTSIDE = re.compile(r"\.\./shared|shared/(?:notes|seeds)|note §|control-laws\.md|mujoco-modeling\.md|mjcf-prototypes/")


def _citations(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if OUTSIDE.search(line)]


def test_the_pattern_finds_the_old_citations():
    outside = "../" + "shared"  # spelled in two parts so that a grep of the repository finds no citation here
    cited = ["(control-laws note §1.2)", f"{outside}/seeds/004_*.txt, section 3", "[T] control-laws.md §4.5",
             "(mujoco-modeling.md §3)"]
    assert all(_citations(c) for c in cited)
    assert not _citations("docs/models.md §1.2, docs/papers.md, docs/mjcf-modeling.md §3, the shared memory")


def test_no_tracked_file_cites_outside_the_repository():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout.split(b"\0")
    this = Path(__file__).resolve().relative_to(ROOT).as_posix()
    found = {}
    for name in (f.decode() for f in files if f):
        path = ROOT / name
        if name == this or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue  # binary
        if hits := _citations(text):
            found[name] = hits
    assert found == {}


def test_the_generated_audit_report_cites_only_the_repository():
    claims = load_claims(claims_file())
    # "does not hold" on both plants: the report then prints every claim's text and explanation
    verdicts = [Verdict(c, plant, "does not hold", "holds", means=[1.0], reason="diverged") for c in claims for plant in PLANTS]
    text = report(verdicts, quick=False)
    assert all(c.id in text for c in claims)
    assert _citations(text) == []
    assert all(c.source.basis in text for c in claims)  # where each threshold comes from


def test_a_generated_comparison_report_cites_only_the_repository(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "triangle_line", "--plant", "nominal", "--duration", "0.1", "--jobs", "1",
                 "--quiet", "--out", str(out)]) == 0
    for name in ("report.md", "results.md"):
        assert _citations((out / name).read_text()) == [], name
