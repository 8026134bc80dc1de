"""Numbers in sentences."""

from __future__ import annotations


def counted(n: int, noun: str) -> str:
    """``"1 station"``, ``"2 stations"``, ``"0 epochs"``.

    Examples
    --------
    >>> counted(1, "epoch"), counted(3, "station")
    ('1 epoch', '3 stations')
    """
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"
