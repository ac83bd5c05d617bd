"""The code base is ruff-clean at 99 columns (the same limit ament_flake8 uses)."""

import shutil
import subprocess

import pytest

from harness import ROOT


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is not installed")
def test_ruff_clean() -> None:
    """`ruff check` finds nothing in src/, tests/ and scripts/."""
    res = subprocess.run(["ruff", "check", "src", "tests", "scripts"], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
