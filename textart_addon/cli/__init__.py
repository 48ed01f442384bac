"""Command-line front end of TextArt (argparse lives here, never in ``core``)."""
from .command import main, build_parser, run

__all__ = ["main", "build_parser", "run"]
