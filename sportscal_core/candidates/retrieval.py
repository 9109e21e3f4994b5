"""Database retrieval as a candidate source: the k nearest poses by edge feature."""
from __future__ import annotations

from ..camera import CameraBatch
from ..database import FeatureDatabase
from ..features import EdgeFeature
from ..refine import DistancePyramid


class RetrievalSource:
    """The ``top_k`` database poses nearest to the edge image's feature (nearest first),
    scaled to the frame. Depends on the global look of the image (the learned feature)."""

    name = "retrieval"

    def __init__(self, database: FeatureDatabase, feature: EdgeFeature, top_k: int):
        self.database, self.feature, self.top_k = database, feature, top_k

    def propose(self, levels: DistancePyramid) -> CameraBatch:
        """The nearest poses; the feature sees the pyramid's copy of the edges resized once
        to its input size."""
        h, w = levels.edges.shape
        idx, _ = self.database.query(
            self.feature.embed(levels.resized(self.feature.input_size)), self.top_k)
        return self.database.camera_batch(idx[0]).scaled((w, h))
