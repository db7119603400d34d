"""`sdflang lsp`: the language server for editors, over stdin and stdout (docs/editors.md)."""
from __future__ import annotations

import click

from .cli import cli


@cli.command()
@click.option("--stdio", is_flag=True, help="talk over stdin/stdout (the default and only "
              "transport; accepted because editors' clients pass it)")
def lsp(stdio):
    """Serve the Language Server Protocol over stdin/stdout for an editor: diagnostics as you
    type, hover, completion, definition, references, rename, outline and formatting. Editors
    start it themselves (editors/README.md)."""
    from .lsp.server import main

    return main()
