"""``aeroservo flutter --converge`` refuses what it cannot do in one line (exit 2).

The convergence itself is tested on the library function (tests/aeroelastic/test_convergence.py).
"""

from __future__ import annotations

import pytest

from aeroservo.cli import main


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--method", "pk", "--converge"], "--method uvlm"),
        (["--alpha-deg", "0", "--converge", "--levels", "5"], "n_levels"),
    ],
)
def test_converge_errors_are_one_line(capsys, extra, needle):
    status = main(["flutter", "luton1991", "--speeds", "80,90", *extra])
    out, err = capsys.readouterr()
    assert status == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], err
    assert "Traceback" not in err
