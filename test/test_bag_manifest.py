r"""The sample bags change only on purpose: ``bags/SHA256SUMS`` is their committed reference.

The samples in ``bags/`` are recordings made by the code under test
(``lab/ssmr_lab/bag_samples.py``). No test takes its expected values from
them, but they are what users try first, so a sample must not change by accident: if the
code that regenerates them regresses and the bags are regenerated with it, the
regression would become the new sample.

- The working tree: every file under ``bags/`` (but ``README.md`` and the manifest) has the
  checksum the manifest lists, and the manifest lists no file that is gone.
- The history (when ``git`` and the repository are there): from the commit that introduced
  the manifest on, every commit that changes a sample file also changes the manifest, so a
  sample and the code that regenerates it never change together unnoticed. The commit is
  named, with the generating code it changed.

After regenerating the samples on purpose (``ssmr bag samples bags --force``), check them
(``ssmr eval``, ``ssmr replay``, the plots) and write the manifest again, in the same
commit::

    cd bags && find . -type f ! -name SHA256SUMS ! -name README.md | sed 's|^\./||' \
        | LC_ALL=C sort | xargs sha256sum > SHA256SUMS
"""

from __future__ import annotations

import hashlib
from pathlib import Path
import shutil
import subprocess

import pytest

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
MANIFEST = BAGS / "SHA256SUMS"
#: Files of bags/ that are not samples.
NOT_SAMPLES = {"README.md", "SHA256SUMS"}
#: The code that makes the samples: the generator and what decides their content.
GENERATORS = (
    "lab/ssmr_lab/bag_samples.py",
    "ssmr_control/core/",
    "ssmr_control/control/",
    "ssmr_control/sim/",
    "ssmr_control/ros/",
)


def _manifest() -> dict[str, str]:
    out: dict[str, str] = {}
    for n, line in enumerate(MANIFEST.read_text().splitlines(), 1):
        digest, sep, name = line.partition("  ")
        assert sep and len(digest) == 64, f"{MANIFEST}:{n}: not 'SHA256  PATH': {line!r}"
        assert name not in out, f"{MANIFEST}:{n}: {name} listed twice"
        out[name] = digest
    return out


def _samples() -> dict[str, str]:
    return {
        p.relative_to(BAGS).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(BAGS.rglob("*"))
        if p.is_file() and p.relative_to(BAGS).as_posix() not in NOT_SAMPLES
    }


def is_sample(path: str) -> bool:
    """A repository path that is a sample file (under bags/, not the README or manifest)."""
    return path.startswith("bags/") and path.removeprefix("bags/") not in NOT_SAMPLES


def violations(commits: list[tuple[str, list[str]]]) -> list[str]:
    """The commits (hash, changed paths) that change a sample but not the manifest."""
    out = []
    for sha, paths in commits:
        samples = [p for p in paths if is_sample(p)]
        if samples and "bags/SHA256SUMS" not in paths:
            gen = [p for p in paths if p.startswith(GENERATORS)]
            also = (
                f", together with the code that makes them ({', '.join(gen[:5])})" if gen else ""
            )
            out.append(
                f"{sha[:10]} changes {', '.join(samples[:5])}{also}, but not bags/SHA256SUMS"
            )
    return out


def test_the_samples_are_the_ones_the_manifest_lists() -> None:
    listed, present = _manifest(), _samples()
    assert listed, "bags/SHA256SUMS lists nothing"
    changed = sorted(n for n in listed.keys() & present.keys() if listed[n] != present[n])
    missing = sorted(listed.keys() - present.keys())
    unlisted = sorted(present.keys() - listed.keys())
    assert not (changed or missing or unlisted), (
        f"bags/ differs from bags/SHA256SUMS: changed {changed}, gone {missing}, "
        f"not listed {unlisted}. A sample changes only on purpose: see this test's docstring."
    )


def test_the_rule_on_commits_catches_a_sample_changed_with_its_generator() -> None:
    """The history check itself, on made-up commits."""
    ok = [
        (
            "a" * 40,
            ["bags/paper_case2/paper_case2.mcap", "bags/SHA256SUMS", "ssmr_control/core/laws.py"],
        ),
        ("b" * 40, ["ssmr_control/core/laws.py", "bags/README.md"]),
    ]
    bad = [
        (
            "c" * 40,
            ["bags/paper_case2/paper_case2.mcap", "lab/ssmr_lab/bag_samples.py"],
        ),
        ("d" * 40, ["bags/table2_case3.live.json"]),
    ]
    assert violations(ok) == []
    found = violations(bad)
    assert len(found) == 2 and "bag_samples.py" in found[0] and "cccccccccc" in found[0]
    assert found[1].startswith("dddddddddd changes bags/table2_case3.live.json, but not")


def _git(*args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(REPO), *args], check=True, capture_output=True, text=True, timeout=60
    ).stdout


def test_every_commit_that_changes_a_sample_changes_the_manifest() -> None:
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip(
            "no git repository here (an installed or unpacked copy): the working tree is checked"
        )
    added = _git("log", "--diff-filter=A", "--format=%H", "--", "bags/SHA256SUMS").split()
    if not added:
        pytest.skip("bags/SHA256SUMS is not committed yet: the working-tree check applies")
    first = added[-1]
    shas = [first] + _git("rev-list", "--reverse", f"{first}..HEAD").split()
    commits = []
    for sha in shas:
        paths = _git("diff-tree", "--no-commit-id", "--name-only", "-r", "--root", sha).split("\n")
        commits.append((sha, [p for p in paths if p]))
    assert violations(commits) == []
