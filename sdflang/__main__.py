"""`python -m sdflang …` runs the command line."""
from .cli import run

run()
