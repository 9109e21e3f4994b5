"""Materialise manifest sources into the footage cache, outside the repository.

``footage_dir()/<id>/`` receives the source's file(s) under their own names, and
``footage_dir()/<id>/labels/`` its label files. Files come from the source repository at the
manifest's commit, read with git: from a local mirror (``--mirror DIR`` or
``$SPORTSCAL_GIT_MIRROR``: ``DIR/<owner>+<name>/repo`` or ``DIR/<owner>+<name>``, bare or not),
else from a blob-less clone of ``https://github.com/<owner>/<name>`` kept in
``footage_dir()/_repos``. A source already materialised at its commit is skipped.
"""
from __future__ import annotations

import fnmatch
import os
import subprocess
from collections.abc import Callable
from pathlib import Path

from ..database import default_cache_dir
from .manifest import Source

__all__ = ["footage_dir", "git_dir_for", "materialise", "source_dir"]

_STAMP = ".commit"


def footage_dir() -> Path:
    """``$SPORTSCAL_FOOTAGE`` if set, else ``<sportscal cache>/footage``."""
    env = os.environ.get("SPORTSCAL_FOOTAGE")
    return Path(env).expanduser() if env else default_cache_dir() / "footage"


def source_dir(source: Source, root: Path | None = None) -> Path:
    """Where a source's files are materialised."""
    return (root or footage_dir()) / source.id


def _git(git_dir: Path, *args: str, binary: bool = False) -> bytes | str:
    res = subprocess.run(["git", "--git-dir", str(git_dir), *args], capture_output=True,
                         check=False)
    if res.returncode != 0:
        raise OSError(f"git {' '.join(args[:2])} in {git_dir}: "
                      f"{res.stderr.decode(errors='replace').strip()}")
    return res.stdout if binary else res.stdout.decode()


def _resolve_git_dir(path: Path) -> Path | None:
    for cand in (path / "repo", path):
        if (cand / ".git").is_dir():
            return cand / ".git"
        if (cand / "objects").is_dir() and (cand / "HEAD").is_file():
            return cand
    return None


def git_dir_for(source: Source, root: Path, mirror: Path | None) -> Path:
    """A git directory holding ``source.commit``: the mirror's, else a clone (made if needed)."""
    key = source.repo.replace("/", "+")
    if mirror is not None:
        found = _resolve_git_dir(mirror / key)
        if found is not None:
            return found
    clone = root / "_repos" / f"{key}.git"
    if not clone.is_dir():
        clone.parent.mkdir(parents=True, exist_ok=True)
        res = subprocess.run(["git", "clone", "--bare", "--filter=blob:none", "--quiet",
                              f"https://github.com/{source.repo}", str(clone)],
                             capture_output=True, check=False)
        if res.returncode != 0:
            raise OSError(f"cannot clone {source.repo}: "
                          f"{res.stderr.decode(errors='replace').strip()}")
    try:
        _git(clone, "cat-file", "-e", f"{source.commit}^{{commit}}")
    except OSError:
        _git(clone, "fetch", "--quiet", "--filter=blob:none", "origin", source.commit)
    return clone


def _export(git_dir: Path, commit: str, path: str, dest: Path) -> int:
    """Write ``path`` (a file, every file of a folder, or every file a glob matches; flat) at
    ``commit`` into ``dest``."""
    glob = any(c in path for c in "*?[")
    root = path.split("*")[0].split("?")[0].split("[")[0].rsplit("/", 1)[0] if glob else path
    listing = _git(git_dir, "ls-tree", "-r", "--name-only", commit, "--", root)
    files = [f for f in listing.splitlines()
             if (fnmatch.fnmatchcase(f, path) if glob
                 else f == path or f.startswith(path.rstrip("/") + "/"))]
    if not files:
        raise OSError(f"{path} not found at {commit[:12]}")
    dest.mkdir(parents=True, exist_ok=True)
    for f in files:
        data = _git(git_dir, "show", f"{commit}:{f}", binary=True)
        if data.startswith(b"version https://git-lfs"):
            raise OSError(f"{f} is a Git LFS pointer, not the file")
        (dest / Path(f).name).write_bytes(data)
    return len(files)


def materialise(sources: list[Source], root: Path | None = None, mirror: Path | None = None,
                log: Callable[[str], None] = print) -> list[Path]:
    """Bring every source into ``root`` (default :func:`footage_dir`); returns their folders.

    Raises OSError naming the source when a file cannot be had (no network, moved, LFS).
    """
    root = root or footage_dir()
    if mirror is None and os.environ.get("SPORTSCAL_GIT_MIRROR"):
        mirror = Path(os.environ["SPORTSCAL_GIT_MIRROR"])
    out = []
    for s in sources:
        dest = source_dir(s, root)
        stamp = dest / _STAMP
        if stamp.is_file() and stamp.read_text().strip() == s.commit:
            log(f"{s.id}: up to date")
            out.append(dest)
            continue
        try:
            git_dir = git_dir_for(s, root, mirror)
            n = _export(git_dir, s.commit, s.path, dest)
            if s.labels:
                _export(git_dir, s.commit, s.labels, dest / "labels")
        except OSError as exc:
            raise OSError(f"footage source {s.id} ({s.repo}): {exc}") from exc
        stamp.write_text(s.commit + "\n")
        log(f"{s.id}: {n} file(s) from {s.repo}@{s.commit[:12]} -> {dest}")
        out.append(dest)
    return out
