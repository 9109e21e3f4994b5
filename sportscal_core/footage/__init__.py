"""Real broadcast footage for judging the product: a manifest of public sources (never the
footage itself, which is copyrighted), materialised into a cache folder outside the repository,
and the keypoint labels some sources carry.

* ``manifest``: :class:`Source` entries of ``manifest.yaml`` and the dev / held-out split;
* ``materialise``: fetch each source's files from its git repository into the cache;
* ``keypoints``: ground-truth homographies from labelled pitch keypoints.
"""
from .keypoints import homography_from_eagle_label
from .manifest import Source, SourceFrame, load_manifest
from .materialise import footage_dir, materialise

__all__ = ["Source", "SourceFrame", "footage_dir", "homography_from_eagle_label",
           "load_manifest", "materialise"]
