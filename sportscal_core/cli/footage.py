"""``sportscal footage list|fetch|cameras``: the real-footage manifest, its materialisation,
and the cameras of its labelled stills."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..footage.manifest import MANIFEST, load_manifest
from ..footage.materialise import footage_dir, materialise, source_dir


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("footage", help="list or fetch the real-footage dev set (never in git)",
                       description="Real broadcast footage named by the manifest is fetched "
                                   "from its source repositories into a cache folder "
                                   "($SPORTSCAL_FOOTAGE, default ~/.cache/sportscal/footage).")
    p.add_argument("action", choices=("list", "fetch", "cameras"),
                   help="cameras: PTZ fits of labelled stills' homographies (dev part unless "
                        "--split), each with the sport's nearest prior position")
    p.add_argument("ids", nargs="*", help="only these sources (default: all)")
    p.add_argument("--manifest", default=str(MANIFEST))
    p.add_argument("--mirror", help="folder of local git mirrors (<owner>+<name>[/repo]); "
                                    "default $SPORTSCAL_GIT_MIRROR, else clone from GitHub")
    p.add_argument("--split", choices=("dev", "held_out"), default="dev",
                   help="cameras: which part of the stills (default dev)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    sources = load_manifest(args.manifest)
    if args.ids:
        known = {s.id for s in sources}
        unknown = [i for i in args.ids if i not in known]
        if unknown:
            raise ValueError(f"not in {args.manifest}: {', '.join(unknown)}")
        sources = [s for s in sources if s.id in args.ids]
    if args.action == "fetch":
        materialise(sources, mirror=Path(args.mirror) if args.mirror else None)
        return 0
    if args.action == "cameras":
        return _cameras([s for s in sources if s.labels], args.split)
    print(f"footage folder: {footage_dir()}")
    for s in sources:
        here = "fetched" if source_dir(s).joinpath(".commit").is_file() else "not fetched"
        print(f"{s.id:32} {s.sport:10} {s.camera:12} {s.split:9} {here:12} {s.repo}:{s.path}")
    return 0


def _cameras(sources, split: str) -> int:
    from ..fields import load_template
    from ..footage.cameras import labelled_cameras, position_summary
    from ..prior import DEFAULT_PRIOR, load_prior

    if not sources:
        raise ValueError("no labelled source among those named")
    for s in sources:
        folder = source_dir(s)
        if not folder.joinpath(".commit").is_file():
            raise FileNotFoundError(f"{s.id}: not fetched; run `sportscal footage fetch {s.id}`")
        prior, template = load_prior(DEFAULT_PRIOR[s.sport]), load_template(s.sport)
        cams = labelled_cameras(s, folder, prior, (template.length, template.width), split)
        print(f"== {s.id} ({split}, {len(cams)} labelled stills; positions of prior "
              f"{prior.name})")
        for c in cams:
            cam = c.camera
            print(f"{c.name:>10} {c.position:>14} centre {np.round(cam.center, 1)} m pan "
                  f"{np.degrees(cam.pan):7.1f} tilt {np.degrees(cam.tilt):6.1f} roll "
                  f"{np.degrees(cam.roll):5.2f} deg f {c.focal_at_reference:6.0f} px")
        print("\n".join(position_summary(cams)))
    return 0
