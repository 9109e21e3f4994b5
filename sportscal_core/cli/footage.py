"""``sportscal footage list|fetch``: the real-footage manifest and its materialisation."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..footage.manifest import MANIFEST, load_manifest
from ..footage.materialise import footage_dir, materialise, source_dir


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("footage", help="list or fetch the real-footage dev set (never in git)",
                       description="Real broadcast footage named by the manifest is fetched "
                                   "from its source repositories into a cache folder "
                                   "($SPORTSCAL_FOOTAGE, default ~/.cache/sportscal/footage).")
    p.add_argument("action", choices=("list", "fetch"))
    p.add_argument("ids", nargs="*", help="only these sources (default: all)")
    p.add_argument("--manifest", default=str(MANIFEST))
    p.add_argument("--mirror", help="folder of local git mirrors (<owner>+<name>[/repo]); "
                                    "default $SPORTSCAL_GIT_MIRROR, else clone from GitHub")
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
    print(f"footage folder: {footage_dir()}")
    for s in sources:
        here = "fetched" if source_dir(s).joinpath(".commit").is_file() else "not fetched"
        print(f"{s.id:32} {s.sport:10} {s.camera:12} {s.split:9} {here:12} {s.repo}:{s.path}")
    return 0
