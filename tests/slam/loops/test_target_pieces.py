"""Each submap's target piece is estimated once, even when two threads want it at once, and only
the last few are kept."""

from __future__ import annotations

import threading
import time

import numpy as np

from slam.config.loops import LoopAdvanced
from slam.graph.submaps import Submap
from slam.loops import target_pieces
from slam.loops.target_pieces import KEPT, TargetPieces
from slam.loops.verification import TargetPiece


def test_a_piece_two_threads_want_is_made_once_and_memory_stays_bounded(monkeypatch) -> None:
    made = []

    def slow_piece(points: np.ndarray, config: LoopAdvanced) -> TargetPiece:
        made.append(points.shape[0])
        time.sleep(0.2)  # long enough for the second thread to arrive meanwhile
        return TargetPiece(points, np.zeros_like(points))

    monkeypatch.setattr(target_pieces, "target_piece", slow_piece)
    submaps = [Submap(k, k, np.full((k + 1, 3), float(k)), None) for k in range(KEPT + 4)]
    pieces = TargetPieces(submaps, LoopAdvanced())
    got = []
    threads = [threading.Thread(target=lambda: got.append(pieces[3])) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert made == [4] and got[0] is got[1]
    for k in range(len(submaps)):
        assert pieces[k].points.shape[0] == k + 1
    assert len(pieces.kept) == KEPT and list(pieces.kept) == list(range(4, KEPT + 4))
    assert len(made) == len(submaps)  # 3 was asked again after newer ones: still kept
