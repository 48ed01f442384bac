"""One error hierarchy for the whole engine.

Every error the core raises is a :class:`TextArtError` (a ``ValueError``) whose message is one
clear sentence meant for the user. Operators turn it into ``self.report({'ERROR'}, str(err))``;
the batch CLI prints it on one line and exits non-zero.
"""


class TextArtError(ValueError):
    """Base class of every error the TextArt engine raises on bad input."""


class GeometryError(TextArtError):
    """Bad knots, degree / control-point mismatch, NaN coordinates, degenerate geometry."""


class FontError(TextArtError):
    """Unreadable font file, unsupported format, missing glyphs."""


class LayoutError(TextArtError):
    """Text cannot be laid out (empty text, no room, bad line count)."""


class RenderError(TextArtError):
    """Camera, lights or visibility cannot be set up."""


class OutputError(TextArtError):
    """A writer cannot produce its file (empty drawing, unwritable path, bad page)."""


class InputError(TextArtError):
    """Bad options or wrong object types given to the engine."""


class TextArtWarning(UserWarning):
    """A warning meant for the user.  Repeats of one kind share a ``group`` (a sentence such as
    "font 'X' has no glyph for these characters") and each names its ``item``; the batch CLI and
    the Blender operators print one summary line per group instead of one line per warning."""

    def __init__(self, message, group=None, item=None):
        super().__init__(message)
        self.group = group
        self.item = item


def as_float_array(values, what, error=None, copy=False):
    """``values`` as a float64 array; anything that is not numbers raises ``error`` (default
    :class:`GeometryError`) naming ``what``."""
    import numpy as np
    try:
        return np.array(values, dtype=float) if copy else np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise (error or GeometryError)(f"{what} must be numbers, got {type(values).__name__} "
                                       f"{str(values)[:40]!r}") from None


__all__ = ["TextArtError", "GeometryError", "FontError", "LayoutError", "RenderError",
           "OutputError", "InputError", "TextArtWarning", "as_float_array"]
