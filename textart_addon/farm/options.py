"""Options of the frame farm (``--workers`` / ``--scheduler`` / ``--resume`` / ``--retries``).

A small frozen dataclass until the project's typed options model lands; each field carries its
default, bounds and help, and :func:`add_cli_arguments` turns them into argparse flags.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from ..core.errors import InputError

__all__ = ["FarmOptions", "add_cli_arguments", "farm_requested"]


@dataclass(frozen=True)
class FarmOptions:
    """How ``--frames`` is spread over Dask workers (see README "Frames on a cluster")."""
    workers: int | None = None          # local worker processes (None: the number of cores)
    scheduler: str | None = None        # tcp://HOST:PORT of an existing Dask scheduler
    resume: bool = False                # skip frames whose outputs exist and are complete
    retries: int = 2                    # re-runs of a frame whose worker died (local cluster)
    connect_timeout: float = 10.0       # seconds to reach --scheduler

    def __post_init__(self):
        if self.workers is not None and not 1 <= int(self.workers) <= 256:
            raise InputError(f"--workers must be between 1 and 256, got {self.workers}.")
        if not 0 <= int(self.retries) <= 100:
            raise InputError(f"--retries must be between 0 and 100, got {self.retries}.")
        if not (self.connect_timeout > 0):
            raise InputError(f"--connect-timeout must be a positive number of seconds, "
                             f"got {self.connect_timeout}.")
        if self.workers is not None and self.scheduler:
            raise InputError("give either --workers (a local cluster) or --scheduler (an existing "
                             "one), not both.")

    @classmethod
    def from_args(cls, args):
        kw = {f.name: getattr(args, f.name) for f in fields(cls)
              if getattr(args, f.name, None) is not None}
        return cls(**kw)


_HELP = {
    "workers": "with --frames: render the frames on N local Dask worker processes "
               "(default: the number of cores when --resume or --retries is given)",
    "scheduler": "with --frames: render on an existing Dask cluster (tcp://HOST:PORT); its "
                 "workers must see the same files and have TextArt + bpy installed",
    "resume": "with --workers/--scheduler: skip frames whose outputs exist and are complete",
    "retries": "with --workers: times a frame is re-run when its worker dies (default 2)",
    "connect_timeout": "seconds to wait for --scheduler (default 10)",
}


def add_cli_arguments(parser):
    """The farm's flags in their own argparse group."""
    g = parser.add_argument_group("frames on Dask (--frames with several processes or machines)")
    g.add_argument("--workers", type=int, default=None, metavar="N", help=_HELP["workers"])
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help=_HELP["scheduler"])
    g.add_argument("--resume", action="store_true", default=None, help=_HELP["resume"])
    g.add_argument("--retries", type=int, default=None, metavar="N", help=_HELP["retries"])
    g.add_argument("--connect-timeout", type=float, default=None, metavar="S",
                   help=_HELP["connect_timeout"])


def farm_requested(args):
    """True when the parsed CLI arguments ask for the Dask path."""
    vals = [getattr(args, k, None) for k in ("workers", "scheduler", "resume", "retries")]
    return any(v is not None and v is not False for v in vals)
