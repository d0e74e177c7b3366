import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# tests/ (nbtools), book/ (the book's own helpers, _support) and benchmarks/ (benchlib, peers)
for _path in (ROOT / "benchmarks", ROOT / "book", ROOT / "tests"):
    sys.path.insert(0, str(_path))
