"""`sdflang fmt FILE…`: each file in the formatter's layout, its comments kept (syntax/format.py):
rewritten in place, or only reported (`--check`) or shown as a diff (`--diff`); `-` is stdin."""
from __future__ import annotations

import difflib
import os
import stat
import sys
from pathlib import Path

import click

from . import atomic, diagnostics as dg, files
from .cli import STDIN, _report, cli
from .console import Console
from .syntax.reader import decode

_EPILOG = """\b
Without options each FILE that changes is written whole or not at all (through a symbolic
link, its target; with its permissions) and named on stderr; `-` reads stdin and writes the
formatted text to stdout. Exit status: 0 ok, 1 a syntax error (or with --check a file that
would change), 2 a usage error (a missing FILE, one that cannot be written).
"""


@cli.command(epilog=_EPILOG)
@click.argument("paths", metavar="FILE…", nargs=-1, required=True,
                type=click.Path(dir_okay=False))
@click.option("--check", is_flag=True,
              help="write nothing; name each file that would change, and exit 1 if one would")
@click.option("--diff", is_flag=True,
              help="write nothing; print each change as a unified diff")
def fmt(paths, check, diff):
    """Format each FILE: one statement a line, blocks indented by two spaces, every comment
    kept (docs/language.md, Formatting)."""
    if list(paths).count("-") > 1:
        raise click.UsageError("`-` (stdin) may be given once")
    status = 0
    for path in paths:
        status = max(status, _format(path, check, diff))
    return status


def _format(path: str, check: bool, diff: bool) -> int:
    """Format one FILE as `fmt` is asked to; its exit status."""
    from .syntax.format import format_text  # the parser: imported by the command that needs it

    console = Console()
    name = STDIN if path == "-" else path
    if path != "-" and (why := files.problem(path)) is not None:
        console.usage_error(f"{path}: {why}")
        return 2
    try:
        data = _read(path, name)
        new = format_text(decode(data, name))
    except dg.SdfError as e:
        return _report(e.diagnostics)
    old = data.decode("utf-8")  # (decode has read it as UTF-8)
    if diff and new != old:
        click.echo(_diff(old, new, name), nl=False)
    if check or diff:
        if check and new != old:
            console.note(f"{name}: would be reformatted")
            return 1
        return 0
    if path == "-":
        click.echo(new, nl=False)
        return 0
    if new == old:
        return 0
    target = Path(os.path.realpath(path))
    why = atomic.problem(target)
    if why is not None:
        console.usage_error(why)
        return 2
    try:
        atomic.write_atomic(target, lambda tmp: Path(tmp).write_bytes(new.encode("utf-8")),
                            mode=stat.S_IMODE(os.stat(target).st_mode))
    except atomic.WriteError as e:
        console.usage_error(str(e))
        return 2
    console.note(f"{name}: reformatted")
    return 0


def _read(path: str, name: str) -> bytes:
    """The bytes of FILE (`-`: stdin), read as a scene's are; SdfError when they cannot be."""
    try:
        return files.read_stream(sys.stdin.buffer) if path == "-" else files.read(path)
    except OSError as e:
        raise dg.SdfError([dg.InputError(None, f"cannot read {name}: {files.error_text(e)}")]
                          ) from None
    except files.Refused as e:
        raise dg.SdfError([dg.InputError(None, f"cannot read {name}: {e.message}", help=e.help)]
                          ) from None


def _diff(old: str, new: str, name: str) -> str:
    """A unified diff from `old` to `new`, both named `name`; a last line without a newline is
    marked as `diff` marks it."""
    out = []
    for line in difflib.unified_diff(_lines(old), _lines(new), name, name):
        out.append(line if line.endswith("\n") else line + "\n\\ No newline at end of file\n")
    return "".join(out)


def _lines(text: str) -> list[str]:
    """The lines of `text`, each with its `\\n` (split there only: str.splitlines would split a
    comment at a form feed or U+2028 too)."""
    lines = text.split("\n")
    return [line + "\n" for line in lines[:-1]] + ([lines[-1]] if lines[-1] else [])
