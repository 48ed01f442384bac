"""Options of the frame farm (``--workers`` / ``--scheduler`` / ``--resume`` / ``--retries`` /
``--connect-timeout``), declared in the project's typed options model (their CLI flags are
generated from it: :data:`textart_addon.cli.flags.GROUPS`)."""
from __future__ import annotations

from ..core.errors import InputError
from ..core.options.base import Options, options_class, opt

__all__ = ["FarmOptions", "farm_requested"]


@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class FarmOptions(Options):
    """How ``--frames`` is spread over Dask workers (README "Frames on several cores or
    machines")."""
    _label = "frames"
    workers: int = opt(None, "with --frames: render the frames on N local Dask worker processes "
                       "(default: one per core)", kind="int", lo=1, hi=256, flag="--workers",
                       cli={"metavar": "N"})
    scheduler: str = opt(None, "with --frames: render on an existing Dask cluster; its workers "
                         "must see the same files and have TextArt and bpy installed",
                         kind="str", flag="--scheduler", cli={"metavar": "tcp://HOST:PORT"})
    resume: bool = opt(False, "with --workers / --scheduler: skip the frames whose outputs exist "
                       "and are complete", flag="--resume", cli={"action": "store_true"})
    retries: int = opt(2, "with --workers: times a frame is re-run when its worker dies",
                       lo=0, hi=100, flag="--retries", cli={"metavar": "N"})
    connect_timeout: float = opt(10.0, "seconds to wait for --scheduler and its first worker",
                                 unit="s", lo=0.0, lo_open=True, hi=3600.0,
                                 flag="--connect-timeout", cli={"metavar": "S"})

    def check(self):
        if self.workers is not None and self.scheduler:
            raise InputError("give either --workers (a local cluster) or --scheduler (an existing "
                             "one), not both.")

    @classmethod
    def from_args(cls, args):
        from ..cli.flags import flag_values
        return cls(**flag_values(args, cls))


def farm_requested(args):
    """True when the parsed CLI arguments ask for the Dask path (any farm flag given)."""
    vals = [getattr(args, k, None) for k in ("workers", "scheduler", "resume", "retries",
                                             "connect_timeout")]
    return any(v is not None and v is not False for v in vals)
