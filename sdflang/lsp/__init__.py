"""`sdflang lsp`: a Language Server Protocol server for `.sdf` scenes."""
