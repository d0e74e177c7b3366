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
    text = "".join(p.read_text() for p in sorted((ROOT / "book" / "api").glob("*.md")))
    documented = set(re.findall(r"\.\. auto(?:function|class):: (\w+)", text))
    documented |= set(re.findall(r"Exported as ``robocal(?:\.\w+)*\.(\w+)``", text))
    public = set()
    for name in ("robocal", "robocal.kinematics", "robocal.data", "robocal.ga", "robocal.nn",
                 "robocal.calibration", "robocal.guards", "robocal.parallel"):
        module = importlib.import_module(name)
        public |= {n for n in module.__all__ if not inspect.ismodule(getattr(module, n))}
    assert len(public) > 150
    assert public - documented == set()


def test_one_page_per_subpackage_each_in_the_toc():
    toc = (ROOT / "_toc.yml").read_text()
    pages = sorted(p.stem for p in (ROOT / "book" / "api").glob("*.md"))
    assert len(pages) >= 8 and all(f"- file: book/api/{p}\n" in toc for p in pages)
    index = (ROOT / "book" / "api.md").read_text()
    assert all(f"(api/{p}.md)" in index for p in pages)
