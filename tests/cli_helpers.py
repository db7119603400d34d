"""The command line run in-process, for the tests of its behaviour."""
from __future__ import annotations

from sdflang.cli import main


def cli(capsys, *args):
    """`main(ARGS)` in-process: (status, stdout, stderr); never a traceback."""
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert isinstance(rc, int)
    assert "Traceback" not in out + err, out + err
    return rc, out, err
