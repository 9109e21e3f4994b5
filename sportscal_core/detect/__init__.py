"""Field-marking detection: RGB frame -> edge image (white markings on black) + surface mask.

``load_detector(name)`` builds a detector by name; every detector follows ``MarkingDetector``
(``name``, ``detect(image_bgr) -> Detection``) and validates its input with ``validate_image``.

Detectors: ``"classical"`` (colour segmentation + ridge filter, no weights; see ``classical``),
``"network"`` (two-stage U-Net, surface then markings, bundled weights; see ``network``).
Others register themselves with ``register_detector(name, factory)``.
"""
from __future__ import annotations

from collections.abc import Callable

from .base import MAX_SIDE, MIN_HEIGHT, MIN_WIDTH, Detection, MarkingDetector, validate_image
from .classical import ClassicalDetector, ClassicalParams

__all__ = [
    "MAX_SIDE",
    "MIN_HEIGHT",
    "MIN_WIDTH",
    "ClassicalDetector",
    "ClassicalParams",
    "Detection",
    "MarkingDetector",
    "available_detectors",
    "load_detector",
    "register_detector",
    "validate_image",
]



def _network_detector(**kwargs: object) -> MarkingDetector:
    from .network import NetworkDetector  # torch is imported only when asked for

    return NetworkDetector(**kwargs)  # type: ignore[arg-type]


_FACTORIES: dict[str, Callable[..., MarkingDetector]] = {"classical": ClassicalDetector,
                                                         "network": _network_detector}


def register_detector(name: str, factory: Callable[..., MarkingDetector]) -> None:
    """Make ``load_detector(name, **kwargs)`` call ``factory(**kwargs)``."""
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(f"detector name must be alphanumeric (with - or _), got {name!r}")
    _FACTORIES[name] = factory


def available_detectors() -> tuple[str, ...]:
    """Registered detector names, sorted."""
    return tuple(sorted(_FACTORIES))


def load_detector(name: str = "classical", **kwargs: object) -> MarkingDetector:
    """A detector by registry name; keyword arguments go to its constructor.

    Raises ValueError for an unknown name (listing the known ones) or bad arguments.
    """
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f"unknown detector {name!r}; available: "
                         f"{', '.join(available_detectors())}") from None
    return factory(**kwargs)
