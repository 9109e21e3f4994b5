"""Field-marking detection: RGB frame -> edge image (white markings on black) + surface mask.

``load_detector(name)`` builds a detector by name; every detector follows ``MarkingDetector``
(``name``, ``detect(image_bgr) -> Detection``) and validates its input with ``validate_image``.

Detectors: ``"classical"`` (colour segmentation + ridge filter, no weights; see ``classical``),
``"classical-indoor"`` (the same, also finding markings darker than a light surface),
``"network"`` (two-stage U-Net, surface then markings, the bundled soccer weights; see
``network``) and ``"network-<sport>"`` for every other sport with bundled weights
(``models/detector_<sport>.pt``). Others register themselves with
``register_detector(name, factory)``.
"""
from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

from .base import (MAX_SIDE, MIN_HEIGHT, MIN_WIDTH, MODEL_DIR, Detection, MarkingDetector,
                   validate_image)
from .classical import ClassicalDetector, ClassicalParams, IndoorDetector

__all__ = [
    "MAX_SIDE",
    "MIN_HEIGHT",
    "MIN_WIDTH",
    "ClassicalDetector",
    "ClassicalParams",
    "IndoorDetector",
    "Detection",
    "MarkingDetector",
    "available_detectors",
    "load_detector",
    "register_detector",
    "register_network_weights",
    "DEFAULT_DETECTOR",
    "default_detector",
    "resolve_detector",
    "validate_image",
]



def _network_detector(weights: str | Path | None = None, **kwargs: object) -> MarkingDetector:
    from .network import NetworkDetector  # torch is imported only when asked for

    return NetworkDetector(weights=weights, **kwargs)  # type: ignore[arg-type]


_FACTORIES: dict[str, Callable[..., MarkingDetector]] = {"classical": ClassicalDetector,
                                                         "classical-indoor": IndoorDetector,
                                                         "network": _network_detector}


def register_network_weights(model_dir: str | Path) -> list[str]:
    """Register ``network-<sport>`` for every ``detector_<sport>.pt`` in ``model_dir``
    (soccer's is plain ``network``); returns the names registered."""
    names = []
    for path in sorted(Path(model_dir).glob("detector_*.pt")):
        sport = path.stem.removeprefix("detector_")
        if sport != "soccer":
            names.append(f"network-{sport}")
            _FACTORIES[names[-1]] = partial(_network_detector, path)
    return names


register_network_weights(MODEL_DIR)


def register_detector(name: str, factory: Callable[..., MarkingDetector]) -> None:
    """Make ``load_detector(name, **kwargs)`` call ``factory(**kwargs)``."""
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(f"detector name must be alphanumeric (with - or _), got {name!r}")
    _FACTORIES[name] = factory


def available_detectors() -> tuple[str, ...]:
    """Registered detector names, sorted."""
    return tuple(sorted(_FACTORIES))


DEFAULT_DETECTOR = {"soccer": "classical", "tennis": "classical",
                    "basketball": "classical", "ice_hockey": "classical",
                    "volleyball": "classical"}
"""Each sport's marking detector, chosen on real footage (``sportscal bench footage``, dev
part), not on the synthetic frames the networks were trained on:

- soccer, ``classical``: it adapts to any surface colour and runs in a few ms; on the 111
  labelled Premier League dev stills it finds the true markings at 4 px with precision 0.70 /
  recall 0.76 against the soccer network's 0.74 / 0.74 at over 10x the time, and it
  calibrates the two WorldCup frames to IoU_part 97.1 / 98.8 % (network 97.0 / 96.7, frame
  17 refused);
- tennis, ``classical`` (2026-12-22, once the prior held the club court's back-fence
  camera): the tennis dev sources trust 1366 of 1392 frames with it against 1294 with
  ``network-tennis``: the club clay clip 143 of 160 against 62 (the network misses the far
  halves of its thin sidelines, and a pose one alley off was trusted), the Roland-Garros clay
  stills 13 of 16 against 16, the broadcast clips 98-100 % with both; 16-24 ms a 1280x720
  frame against 25-37 ms (before the club camera: 1232 with the network against 1227);
- volleyball, ``classical`` (2026-12-22; before: its network, chosen on the synthetic bag):
  the PlusLiga dev clip trusts 282 of 300 frames with it, 0 with ``network-volleyball``
  (which still calibrates the synthetic ``bags/volleyball_synthetic``, where ``classical``
  trusts none);
- basketball and ice hockey, ``classical``: their lines are often darker than the surface
  (``classical-indoor`` and their networks find those: the basketball dev clip's navy lines
  on light wood), but no detector calibrates a dev frame of either yet."""


DEFAULT = "default"
"""The detector name that stands for the sport's :func:`default_detector`."""


def default_detector(sport: str) -> str:
    """The sport's default marking detector (:data:`DEFAULT_DETECTOR`; ``classical`` for a
    sport not listed)."""
    return DEFAULT_DETECTOR.get(sport, "classical")


def resolve_detector(name: str | None, sport: str) -> str | None:
    """``name``, or the sport's default detector for ``"default"`` (None stays None)."""
    return default_detector(sport) if name == DEFAULT else name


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
