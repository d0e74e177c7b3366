"""The book's API reference lists every public name of robocal (tools/api_page.py)."""
import re
import subprocess
import sys
from pathlib import Path

import robocal

ROOT = Path(__file__).resolve().parents[1]


def test_api_page_is_current():
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "api_page.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_every_public_name_is_documented():
    text = (ROOT / "book" / "api.md").read_text()
    documented = set(re.findall(r"\.\. auto(?:function|class):: (\w+)", text))
    documented |= set(re.findall(r"\.\. autodata:: robocal\.\w+\.(\w+)", text))
    documented |= set(re.findall(r"Exported as ``robocal\.(\w+)``", text))
    public = {n for n in dir(robocal) if not n.startswith("_")
              and not type(getattr(robocal, n)).__name__ == "module"}
    assert public - documented == set()
