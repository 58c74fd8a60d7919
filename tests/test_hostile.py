"""Hostile or careless files and paths: what a file that is not what it claims, a path that cannot
be written, or text that would drive the terminal does to spinopt. Each test is a reproducer of a
defect, held to the command line's contract (exit 2, no traceback, a message naming the file, key
or option, the value and the fix).

Oracles: the documented rules (problems/README.md's thrust.file rules, the export directory rule,
CasADi's function-name rule, matplotlib's formats) and, for what must not leak or reach the
terminal, the bytes of the output itself (no line of a secret file, no ESC or BEL byte).
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from spinopt.cli import main
from spinopt.errors import ProblemError, SpinoptError
from spinopt.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
SCOUT_TEXT = (ROOT / "problems" / "scout_like.yaml").read_text()
SECRET = "root:$6$TOPSECRETHASH:19000:0:99999:7:::"


def cli(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "spinopt.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def refused(proc: subprocess.CompletedProcess) -> str:
    """The CLI's refusal contract: exit 2, one message, no traceback; the message."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-800:])
    assert "Traceback" not in proc.stderr, proc.stderr[-800:]
    assert "spinopt: error: " in proc.stderr
    return proc.stderr


def motor_problem(tmp_path, motor: str) -> Path:
    """The Scout-like stage with ``thrust: {file: <motor>}`` (the burn time from the curve)."""
    path = tmp_path / "stage.yaml"
    path.write_text(SCOUT_TEXT.replace("  burn_time: 30 s", "  # burn_time from the curve")
                    .replace("thrust: 17.3 kN", f"thrust: {{file: {json.dumps(motor)}}}"))
    return path


# ------------------------------------------------------------------------------------------
# thrust.file naming a file that is not a motor file


@pytest.mark.parametrize("content", [
    f"{SECRET}\ndaemon:*:19000:0:99999:7:::\nbin:SECONDSECRET:19000\n",  # /etc/shadow-like
    "555b9717a000-555b9717b000 r--p 00000000 fe:00 26723   /usr/bin/TOPSECRET\n",  # /proc/self/maps
    "password = TOPSECRET\n0 1\n",
    "; a comment line first\nTOPSECRET 1 2 3 4 5\n",
])
def test_a_file_that_is_not_a_motor_file_is_refused_without_quoting_it(tmp_path, content):
    """Reproducer: thrust: {file: /etc/shadow} was refused with the file's first line (and later
    lines) in the message. Oracle: the rule (problems/README.md): a file whose first non-comment
    line is not a RASP header in outline is "not a RASP .eng motor file", named with its path and
    size and what was expected; no text of it appears in the message."""
    secret = tmp_path / "secret"
    secret.write_text(content)
    path = motor_problem(tmp_path, str(secret))
    with pytest.raises(ProblemError) as exc:
        load_problem(path)
    message = str(exc.value)
    assert message.startswith(f"{path}: vehicle.thrust.file: motor file {secret}: not a RASP .eng "
                              f"motor file ({len(content.encode())} bytes)")
    assert "a motor file starts with the header name diameter length" in message
    assert "TOPSECRET" not in message and "SECONDSECRET" not in message
    for line in content.splitlines():
        assert line.strip(" ;") not in message
    err = refused(cli("simulate", path, "--model", "linear"))
    assert "TOPSECRET" not in err and "not a RASP .eng motor file" in err


def test_relative_paths_out_of_the_problem_folder_are_refused_the_same_way(tmp_path):
    """Reproducer: ../../../etc/passwd quoted the passwd file's first line. Oracle: the same rule,
    on a path that climbs out of the problem's folder (a planted file stands in for passwd)."""
    (tmp_path / "etc").mkdir()
    (tmp_path / "etc" / "passwd").write_text("root:x:0:0:TOPSECRET:/root:/bin/bash\n")
    deep = tmp_path / "a" / "b" / "c"
    deep.mkdir(parents=True)
    path = motor_problem(deep, "../../../etc/passwd")
    err = refused(cli("simulate", path, "--model", "linear"))
    assert "TOPSECRET" not in err and "root:x" not in err
    assert "../../../etc/passwd: not a RASP .eng motor file (37 bytes)" in err


def test_a_motor_file_with_a_bad_row_quotes_only_the_offending_token(tmp_path):
    """Oracle: the rule: in a file that is a motor file, a message quotes at most the token at
    fault, not the rest of its line."""
    (tmp_path / "m.eng").write_text("X 100 500 P 1.2 2.0 t\n0 100\n1 TOKEN ; TOPSECRET after it\n2 0\n"
                                    "3 4 TOPSECRET\n")
    with pytest.raises(ProblemError, match=r'line 3: "TOKEN" is not a plain number; a row is two') as exc:
        load_problem(motor_problem(tmp_path, "m.eng"))
    assert "TOPSECRET" not in str(exc.value)
    (tmp_path / "m.eng").write_text("X 100 500 P 1.2 2.0 t\n0 100\n1 2 TOPSECRET\n")
    with pytest.raises(ProblemError, match=r"line 3: has 3 fields; a row is two plain numbers") as exc:
        load_problem(motor_problem(tmp_path, "m.eng"))
    assert "TOPSECRET" not in str(exc.value)
