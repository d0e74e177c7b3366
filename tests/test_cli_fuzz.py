"""Random argument lists and files on the command line: an exit status and a message, never a
traceback, an internal error or a raw control character on the terminal."""
import os
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robocal
from robocal.cli import main

INTERNAL = re.compile(r"failed: (TypeError|AttributeError|IndexError|KeyError|NameError|"
                      r"ZeroDivisionError|AssertionError|RecursionError|UnboundLocalError|"
                      r"OverflowError)")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    r = robocal.kr6r900()
    q = robocal.sample_joints(r, 30, rng=0)
    robocal.write_measurements(d / "m.csv", q, r.fk(q)[:, :3, 3], unit="rad")
    assert main(["calibrate", str(d / "m.csv"), "--robot", "kr6r900", "--unit", "rad", "--out",
                 str(d / "res"), "-q"]) == 0
    (d / "empty.csv").write_text("")
    (d / "junk.csv").write_bytes(b"\xff\xfe\x00q1,\x1b[2J\n1,2\n")
    (d / "bom.csv").write_text("\ufeffq1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2,3\n")
    (d / "esc.json").write_text((d / "res.json").read_text().replace(
        '"warnings": []', '"warnings": ["\\u001b[2J\\u001b]0;owned\\u0007"]'))
    (d / "bad.toml").write_text("name = 3\nconvention = 'x'\n")
    (d / "arm.toml").write_text(Path(robocal.__file__).parent.parent.joinpath(
        "examples", "kr6r900.toml").read_text())
    (d / "bad.urdf").write_text("<robot><joint name='j'/></robot>")
    (d / "arm.urdf").write_text(robocal.to_urdf(r))
    (d / "arm.urdf.xacro").write_text("<robot xmlns:xacro='x'><xacro:include/></robot>")
    (d / "sub").mkdir()
    os.symlink(d / "nowhere", d / "dangling.csv")
    return d


FILES = ["m.csv", "res.json", "empty.csv", "junk.csv", "bom.csv", "esc.json", "bad.toml",
         "arm.toml", "bad.urdf", "arm.urdf", "arm.urdf.xacro", "sub", "dangling.csv", "none.csv",
         "out", "out.json", "sub/out"]
WORDS = ["calibrate", "report", "compensate", "export", "--robot", "kr6r900", "ur10", "--unit",
         "rad", "deg", "--out", "--frames", "estimate", "given", "--method", "lm", "frames",
         "--holdout", "0.2", "1.5", "-1", "nan", "--seed", "--test", "--urdf", "--name", "--fix",
         "--force", "--max-rms", "--max-miss", "--effort", "--velocity", "-q", "--version",
         "--help", "", "\x00", "\ufeffm.csv", "\x1b[31m", "1e308"]
token = st.one_of(st.sampled_from(WORDS), st.sampled_from(FILES), st.text(max_size=8))
file = st.one_of(st.sampled_from(FILES), token)
argv = st.one_of(
    st.lists(token, max_size=8),
    st.tuples(file, st.sampled_from(["kr6r900", "ur10", "arm.toml", "arm.urdf", "bad.toml",
                                     "arm.urdf.xacro"]), st.sampled_from(["rad", "deg"]), file,
              st.lists(token, max_size=3)).map(
        lambda t: ["calibrate", t[0], "--robot", t[1], "--unit", t[2], "--out", t[3], *t[4]]),
    st.tuples(st.sampled_from(["report", "compensate", "export"]), file, file,
              st.lists(token, max_size=4)).map(lambda t: [t[0], "res.json", t[1], "--unit",
                                                          "rad", "--out", t[2], "--test", t[1],
                                                          *t[3]]),
    st.tuples(st.sampled_from(["calibrate", "report", "compensate", "export"]),
              st.lists(token, max_size=9)).map(lambda t: [t[0], *t[1]]))


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(argv)
def test_the_command_line_never_shows_a_traceback(folder, capsys, args):
    old = os.getcwd()
    os.chdir(folder)
    try:
        code = main(args)
    finally:
        os.chdir(old)
        for name in ("out", "out.json", "sub/out", "sub/out.json"):     # let writes repeat
            if (folder / name).is_file():
                (folder / name).unlink()
    out, err = capsys.readouterr()
    assert code in (0, 1, 2), args
    assert "Traceback" not in out + err and not INTERNAL.search(err), (args, err)
    for line in (out + err).splitlines():
        assert line.isprintable(), (args, line)


def test_a_stored_escape_code_is_shown_not_sent(folder, capsys):
    assert main(["report", str(folder / "esc.json")]) == 0
    out, _ = capsys.readouterr()
    assert "\x1b" not in out and "\\x1b[2J" in out and all(map(str.isprintable, out.splitlines()))

