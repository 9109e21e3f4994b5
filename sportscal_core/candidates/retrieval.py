"""Database retrieval as a candidate source: the k nearest poses by edge feature."""
from __future__ import annotations

import numpy as np

from ..camera import CameraBatch, ImageSize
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
        return self.retrieve(levels.resized(self.feature.input_size), (w, h))

    def retrieve(self, edges: np.ndarray, image_size: ImageSize) -> CameraBatch:
        """The nearest poses of an edge image (any size the feature takes), for a frame of
        ``image_size`` (w, h)."""
        idx, _ = self.database.query(self.feature.embed(edges), self.top_k)
        return self.database.camera_batch(idx[0]).scaled(image_size)
