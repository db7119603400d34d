"""The language server (`sdflang lsp`): diagnostics, hover, completion, navigation and formatting for editors."""
