"""`python -m sdflang …` runs the command line."""
from .cli import run

if __name__ == "__main__":  # not when a worker process started by spawn imports it (cluster.py)
    run()
