"""The submaps' target pieces (thinned points and normals), each made once however many targets
it joins, and only the last few kept: the search visits targets in submap order, so a piece's
next use comes soon or never, and memory stays flat however long the drive."""

from __future__ import annotations

import threading
from collections import OrderedDict

from slam.config.loops import LoopAdvanced
from slam.graph.submaps import Submap
from slam.loops.verification import TargetPiece, target_piece

KEPT = 8  # pieces held: a target's three submaps and the next targets' on two threads


class TargetPieces:
    def __init__(self, submaps: list[Submap], config: LoopAdvanced) -> None:
        self.submaps = {s.anchor: s for s in submaps}
        self.config = config
        self.kept: OrderedDict[int, TargetPiece] = OrderedDict()
        self.making: dict[int, threading.Event] = {}  # pieces a thread is estimating now
        self.lock = threading.Lock()

    def __getitem__(self, anchor: int) -> TargetPiece:
        while True:
            with self.lock:
                if anchor in self.kept:
                    self.kept.move_to_end(anchor)
                    return self.kept[anchor]
                making = self.making.get(anchor)
                if making is None:
                    self.making[anchor] = threading.Event()
                    break
            making.wait()  # another thread's: use it once made
        piece = None
        try:
            piece = target_piece(self.submaps[anchor].points, self.config)
        finally:
            with self.lock:
                if piece is not None:
                    self.kept[anchor] = piece
                    while len(self.kept) > KEPT:
                        self.kept.popitem(last=False)
                self.making.pop(anchor).set()  # a waiter finds the piece, or makes it itself
        return piece
