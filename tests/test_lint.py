"""ruff (configured in pyproject.toml) finds nothing in the package, tests, benchmarks and tools."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff():
    exe = Path(sys.executable).with_name("ruff")
    return str(exe) if exe.exists() else shutil.which("ruff")


@pytest.mark.skipif(_ruff() is None and not os.environ.get("CI"),
                    reason="ruff is not installed (requirements.txt pins it)")
def test_ruff_is_clean():
    proc = subprocess.run([_ruff(), "check", "--no-cache", "robocal", "tests", "benchmarks", "book/_support", "examples",
                           "tools", "dev.py"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.skipif(_ruff() is None and not os.environ.get("CI"),
                    reason="ruff is not installed (requirements.txt pins it)")
def test_ruff_catches_an_unused_import(tmp_path):
    """The check above can fail: the same configuration flags an unused import."""
    bad = tmp_path / "bad.py"
    bad.write_text("import os\n")
    proc = subprocess.run([_ruff(), "check", "--no-cache", "--config",
                           str(ROOT / "pyproject.toml"), str(bad)], capture_output=True, text=True)
    assert proc.returncode == 1 and "F401" in proc.stdout
