"""The book's API reference lists every public name of robocal (tools/api_page.py)."""
import importlib
import inspect
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_api_page_is_current():
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "api_page.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_every_public_name_is_documented():
    text = (ROOT / "book" / "api.md").read_text()
    documented = set(re.findall(r"\.\. auto(?:function|class):: (\w+)", text))
    documented |= set(re.findall(r"Exported as ``robocal(?:\.\w+)*\.(\w+)``", text))
    public = set()
    for name in ("robocal", "robocal.kinematics", "robocal.data", "robocal.ga", "robocal.nn",
                 "robocal.calibration", "robocal.parallel"):
        module = importlib.import_module(name)
        public |= {n for n in module.__all__ if not inspect.ismodule(getattr(module, n))}
    assert len(public) > 150
    assert public - documented == set()
