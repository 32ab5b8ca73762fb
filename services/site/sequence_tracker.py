"""Per-key sequence checking that tells restarts and replays apart from reordering.

Within one sender epoch a sequence number must grow: a repeat is a duplicate, a smaller one
is reordering (both dropped), a jump is loss (counted, accepted). A new epoch is a new sender
(a restarted process, a replay loop) and starts a fresh sequence.
"""

from __future__ import annotations

from collections import OrderedDict
from enum import Enum


class SeqVerdict(Enum):
    IN_ORDER = "in_order"
    NEW_EPOCH = "new_epoch"
    GAP = "gap"
    DUPLICATE = "duplicate"
    REORDERED = "reordered"

    @property
    def accepted(self) -> bool:
        return self in _ACCEPTED


_ACCEPTED = frozenset([SeqVerdict.IN_ORDER, SeqVerdict.NEW_EPOCH, SeqVerdict.GAP])
# Module-level names for the verdicts: a member looked up on the Enum class goes through its
# metaclass, ~10x a global's cost, and a site's receive path reads them for every sample.
IN_ORDER = SeqVerdict.IN_ORDER
NEW_EPOCH = SeqVerdict.NEW_EPOCH
GAP = SeqVerdict.GAP
DUPLICATE = SeqVerdict.DUPLICATE
REORDERED = SeqVerdict.REORDERED


class SequenceTracker:
    """Tracks the last sequence number of each sender epoch seen on one key."""

    # Slots: the receive path reads and writes these for every sample, cold (a slot is read
    # at a fixed offset; an instance dict is probed first).
    __slots__ = ("_max_epochs", "duplicates", "last_by_epoch", "lost", "new_epochs", "received",
                 "reordered")  # fmt: skip

    def __init__(self, max_epochs: int = 16) -> None:
        self.last_by_epoch: OrderedDict[int, int] = OrderedDict()
        """Last accepted sequence number per sender epoch. Read-only outside this class,
        except for the in-order case that `fast_path.SampleReceiver._deliver` handles
        inline (as `check` would: store seq, count it received)."""
        self._max_epochs = max_epochs
        self.received = 0
        self.lost = 0
        self.duplicates = 0
        self.reordered = 0
        self.new_epochs = 0

    def last_seq(self, epoch: int) -> int:
        return self.last_by_epoch.get(epoch, 0)

    def check(self, epoch: int, seq: int) -> SeqVerdict:
        self.received += 1
        last = self.last_by_epoch.get(epoch)
        if last is None:
            self.new_epochs += 1
            self.last_by_epoch[epoch] = seq
            if len(self.last_by_epoch) > self._max_epochs:
                self.last_by_epoch.popitem(last=False)
            return NEW_EPOCH
        if seq == last + 1:
            self.last_by_epoch[epoch] = seq
            return IN_ORDER
        if seq > last:
            self.lost += seq - last - 1
            self.last_by_epoch[epoch] = seq
            return GAP
        if seq == last:
            self.duplicates += 1
            return DUPLICATE
        self.reordered += 1
        return REORDERED
