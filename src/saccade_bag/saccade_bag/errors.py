"""Errors and warnings of the bag tools (pure)."""

from __future__ import annotations

__all__ = ["BagError", "DamagedBagWarning", "TruncatedBagError", "TruncatedBagWarning"]


class BagError(ValueError):
    """A bag cannot be read: not MCAP, damaged, an unsupported layout or encoding (the message names the file)."""


class TruncatedBagError(BagError):
    """An MCAP file has no footer: its writer did not finish (killed) or it was cut short."""


class TruncatedBagWarning(UserWarning):
    """A truncated MCAP file was read with ``recover=True``: the intact part was kept, the rest dropped."""


class DamagedBagWarning(UserWarning):
    """A damaged record inside an MCAP file (a chunk failing its CRC) was passed over; the records after it were read."""
