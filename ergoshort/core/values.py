"""Numbers a user typed (an option, a `--set`, a config file), checked in one place: finite and
within their bounds, or a `UsageError` naming the value."""
from __future__ import annotations

import math

from .errors import UsageError

# the bounds of the shared options: large enough for any real run, small enough that a typo is caught
MAX_COUNT = 10 ** 7          # plans, prompts, limits
MAX_SEED = 2 ** 32 - 1       # what numpy and torch seeds take


def number(text, kind=float, lo=None, hi=None, name: str = "value"):
    """`text` as `kind`, finite and within [lo, hi]; UsageError naming `name` otherwise.

    >>> number("3", int, 1, 64, "--samples")
    3
    >>> number("inf", float, 0, None, "lr")
    Traceback (most recent call last):
    ...
    ergoshort.core.errors.UsageError: lr: must be a finite number, got 'inf'
    """
    what = "a whole number" if kind is int else "a number"
    try:
        v = kind(text)
    except (ValueError, TypeError, OverflowError):
        raise UsageError(f"{name}: expected {what}, got {text!r}") from None
    if kind is float and not math.isfinite(v):
        raise UsageError(f"{name}: must be a finite number, got {text!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        g = lambda x: str(x) if isinstance(x, int) else f"{x:g}"  # noqa: E731
        span = (f"from {g(lo)} to {g(hi)}" if lo is not None and hi is not None
                else f"at least {g(lo)}" if lo is not None else f"at most {g(hi)}")
        raise UsageError(f"{name}: must be {span}, got {text!r}")
    return v
