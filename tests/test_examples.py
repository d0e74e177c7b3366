"""examples/make_examples.py still runs against the package and writes the committed files."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def test_make_examples_reproduces_the_committed_measurements(tmp_path):
    shutil.copy(EXAMPLES / "make_examples.py", tmp_path)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "make_examples.py"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    written = sorted(p.name for p in tmp_path.glob("*.csv"))
    assert written == ["kr6_targets.csv", "kr6_tracker.csv"]
    for name in written:
        assert (tmp_path / name).read_bytes() == (EXAMPLES / name).read_bytes(), name
