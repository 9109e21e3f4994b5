"""Where starting poses for the refinement come from, behind one Protocol."""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from ..camera import CameraBatch
from ..refine import DistancePyramid


@runtime_checkable
class CandidateSource(Protocol):
    """Proposes starting cameras for one edge image; the refinement aligns them all and the
    best aligned wins, so a source may propose wrong cameras but should include a close one."""

    name: str

    def propose(self, levels: DistancePyramid) -> CameraBatch:
        """Cameras (best first where the source can tell) for the full-resolution frame of
        ``levels.edges`` (its image size); possibly empty."""
