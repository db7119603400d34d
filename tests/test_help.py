"""Diagnostics that help: the form of a several-form built-in chosen by the names given, one
error per mistake (no cascades), help for what users of other SDF tools type, warnings, and the
statements that may end with an optional `;`."""
from __future__ import annotations

import pytest

import sdflang
from sdflang import diagnostics as dg


def only(src: str) -> dg.Diagnostic:
    diags = sdflang.check(src, name="t.sdf")
    assert len(diags) == 1, "\n".join(d.render() for d in diags)
    return diags[0]


# ------------------------------------------------------------------ an optional `;` after a block
@pytest.mark.parametrize("src", [
    "for i in range(3) { translate(i, 0, 0) sphere; };\n",
    "def f() { sphere; };\nf();\n",
    "let pts = [1, 2];\nfor p in pts { sphere(p); };\n",
    "def f(n) { for i in range(n) { sphere; }; };\nf(2);\n",
])
def test_a_block_statement_may_be_followed_by_a_semicolon(src):
    assert sdflang.check(src) == []
